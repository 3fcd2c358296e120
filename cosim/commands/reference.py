"""`cosim reference`: the paper's scenario in one Python loop (no FMI), beside Table 3."""
from __future__ import annotations

from ..master.files import check_writable
from .common import CONTROLLERS, HORIZON_HELP, positive_float


def register(sub) -> None:
    p = sub.add_parser("reference", help="monolithic reference run of the paper's scenario (no FMI)")
    p.add_argument("--controller", choices=CONTROLLERS + ("all",), default="all")
    p.add_argument("--stop-time", type=positive_float("--stop-time"), default=10.0, help="s (default 10)")
    p.add_argument("--step", type=positive_float("--step"), default=1e-3, help="sampling period, s (default 1e-3)")
    p.add_argument("--horizon", type=positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the figures as JSON")
    p.set_defaults(execute=cmd_reference)


def cmd_reference(controller: str, stop_time: float, step: float, horizon: float, json_file: str | None) -> int:
    from fmu_src.laws import make_law

    from ..paper.metrics import joint_figures
    from ..paper.reference import simulate
    from ..paper.report import comparison_table, horizon_for, write_json

    horizon = horizon_for(horizon, 0.0, stop_time)
    json_path = check_writable(json_file, "--json") if json_file else None
    keys = CONTROLLERS if controller == "all" else (controller,)
    results = {}
    for key in keys:
        law = make_law(key)
        trace = simulate(law, stop_time=stop_time, step=step)  # a time grid that is not whole is a UsageError, as for a run
        results[law.name] = joint_figures(trace.time, trace.e, trace.tau, horizon)
    print(comparison_table(results, horizon))
    if json_path:
        write_json(json_path, results)
        print(f"wrote {json_path}")
    return 0
