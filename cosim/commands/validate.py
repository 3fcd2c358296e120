"""`cosim validate`: FMPy's checks plus ours; errors apart from recommendations."""
from __future__ import annotations

from pathlib import Path

from ..master.validate import DYNAMIC_TIMEOUT
from .common import add_fmi_version, add_fmu_dir, counted, fmus_in, positive_float


def register(sub) -> None:
    p = sub.add_parser("validate", help="check FMUs: FMPy's validation plus ours; exit code = number of errors. It runs each FMU's "
                                         "code (in a child process with a time limit) unless --static")
    p.add_argument("fmus", nargs="*", metavar="FMU", help="FMU files (default: the four built ones in --fmu-dir, with --strict)")
    p.add_argument("--strict", action="store_true", help="count the warnings (our recommendations beyond the standard) as errors")
    p.add_argument("--static", action="store_true", help="only read the FMUs: run none of their code (no instantiation, no steps)")
    p.add_argument("--timeout", type=positive_float("--timeout"), default=DYNAMIC_TIMEOUT, metavar="SECONDS",
                   help=f"time limit of each FMU's dynamic checks (default {DYNAMIC_TIMEOUT:g} s)")
    add_fmu_dir(p)
    add_fmi_version(p, "our FMUs validated when no FMU is given", with_fmu_dir=True)
    p.set_defaults(execute=cmd_validate)


def _unreadable(path: str) -> list[str]:
    """Why ``path`` is not an FMU file to validate, or nothing."""
    if Path(path).is_dir():
        return ["is a folder, not an FMU file (give the .fmu; an extracted FMU is not validated)"]
    return [] if Path(path).is_file() else ["no such file"]


def cmd_validate(fmus: list[str], fmu_dir: str, strict: bool, static: bool, timeout: float, fmi_version: int | None = None) -> int:
    from ..master.validate import problems

    if not fmus:
        fmus = [str(p) for p in fmus_in(fmu_dir, fmi_version=fmi_version)]
        strict = True  # our own FMUs meet our recommendations too
    total = 0
    for path in fmus:
        errors, warnings = (_unreadable(path), []) if _unreadable(path) else problems(path, dynamic=not static, timeout=timeout)
        total += len(errors) + (len(warnings) if strict else 0)
        counts = [counted(len(found), kind) for found, kind in ((errors, "error"), (warnings, "warning")) if found]
        print(f"{path}: {', '.join(counts) or 'ok'}")
        for error in errors:
            print(f"  - error: {error}")
        for warning in warnings:
            print(f"  - warning: {warning}")
    return min(total, 125)
