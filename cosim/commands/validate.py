"""`cosim validate`: FMPy's checks plus ours; errors apart from recommendations."""
from __future__ import annotations

from pathlib import Path

from .common import _counted, _ensure_fmus, _fmu_dir


def register(sub) -> None:
    p = sub.add_parser("validate", help="check FMUs: FMPy's validation plus ours; exit code = number of errors")
    p.add_argument("fmus", nargs="*", metavar="FMU", help="FMU files (default: the four built ones in --fmu-dir, with --strict)")
    p.add_argument("--strict", action="store_true", help="count the warnings (our recommendations beyond the standard) as errors")
    _fmu_dir(p)
    p.set_defaults(execute=cmd_validate)


def cmd_validate(fmus: list[str], fmu_dir: str, strict: bool) -> int:
    from ..master.validate import problems

    if not fmus:
        fmus = [str(p) for p in _ensure_fmus(fmu_dir)]
        strict = True  # our own FMUs meet our recommendations too
    total = 0
    for path in fmus:
        errors, warnings = (["no such file"], []) if not Path(path).is_file() else problems(path)
        total += len(errors) + (len(warnings) if strict else 0)
        counts = [_counted(len(found), kind) for found, kind in ((errors, "error"), (warnings, "warning")) if found]
        print(f"{path}: {', '.join(counts) or 'ok'}")
        for error in errors:
            print(f"  - error: {error}")
        for warning in warnings:
            print(f"  - warning: {warning}")
    return min(total, 125)
