"""`cosim robustness`: APIDSM over random draws of the plant's uncertainty, in parallel."""
from __future__ import annotations

import os

from ..master.files import check_writable
from ..supervise import SIGNALS
from .common import add_fmi_version, add_fmu_dir, checked_type, paper_system_in, positive_float, whole_count


def register(sub) -> None:
    p = sub.add_parser("robustness", help="APIDSM over random draws of the plant's uncertainty, in parallel")
    p.add_argument("--samples", type=whole_count("--samples"), default=20, help="number of draws (default 20)")
    p.add_argument("--seed", type=checked_type("--seed", int, "a whole number", "a whole number >= 0", lambda v: v >= 0), default=0,
                   help="seed of the draws (default 0); results depend only on it")
    p.add_argument("--workers", type=whole_count("--workers"), help="parallel processes (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--stop-time", type=positive_float("--stop-time"), default=10.0, help="s (default 10, at least 10)")
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write every sample's draws and figures as JSON")
    add_fmu_dir(p)
    add_fmi_version(p, "the paper system's FMUs", with_fmu_dir=True)
    p.set_defaults(execute=cmd_robustness)


def cmd_robustness(samples: int, seed: int, workers: int | None, scheduler: str | None, stop_time: float,
                   json_file: str | None, fmu_dir: str, fmi_version: int | None = None) -> int:
    import time

    from ..paper.report import write_json
    from ..paper.robustness import Stop, study, table, worst
    from ..supervise import Interrupted

    json_path = check_writable(json_file, "--json") if json_file else None
    system = paper_system_in("apidsm", fmu_dir, fmi_version=fmi_version)
    began = time.perf_counter()
    stop = Stop()
    SIGNALS.watch(stop)  # Ctrl-C: the samples under way finish, no other starts
    try:
        results = study(samples, seed, system.components["plant"], system.components["controller"], stop_time=stop_time,
                        workers=workers, scheduler=scheduler, stop=stop)
    finally:
        SIGNALS.watch(None)
    elapsed = time.perf_counter() - began
    if results:
        print(table(results))
    passed = sum(r["passed"] for r in results)
    where = f"on the dask scheduler {scheduler}" if scheduler else f"in {workers or os.cpu_count() or 1} processes"
    print(f"{passed} of {len(results)} samples passed (seed {seed}; {elapsed:.1f} s {where})")
    if results:
        w = worst(results)
        print(f"worst case: sample {w['index']}: " + ", ".join(f"{k.split('.', 1)[1]} = {v:.4g}" for k, v in w["draws"].items())
              + (f"; steady error {max(w['steady_error']):.3g} rad" if "steady_error" in w else "")
              + ("" if w["passed"] else f"; FAILED: {w['reason']}"))
    if json_path:
        write_json(json_path, {"seed": seed, "samples": results, "worst": w["index"] if results else None, "passed": passed,
                               "complete": stop.reason is None})
        print(f"wrote {json_path}" + ("" if stop.reason is None else f" ({len(results)} of {samples} samples)"))
    if stop.reason:
        raise Interrupted(f"{stop.reason} after {len(results)} of {samples} samples", SIGNALS.exit_code)
    return 0 if passed == len(results) else 1
