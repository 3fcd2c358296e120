"""The `cosim` command line: one function per subcommand, flags one-to-one with its arguments.

Every user error ends in a one-line message on stderr and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from .errors import CosimError, UsageError

CONTROLLERS = ("apidsm", "itsm", "anftsm")


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line: 'cosim: error: ...'."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive_float(name: str):
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number, got {text!r}") from None
        if not (math.isfinite(value) and value > 0.0):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number > 0, got {text!r}")
        return value

    return parse


def cmd_reference(controller: str, stop_time: float, step: float, horizon: float, json_file: str | None) -> int:
    from fmu_src.laws import make_law
    from fmu_src.metrics import joint_figures
    from fmu_src.reference import simulate

    from .report import comparison_table, write_json

    if horizon > stop_time:
        raise UsageError(f"--horizon {horizon:g} must not exceed --stop-time {stop_time:g}")
    keys = CONTROLLERS if controller == "all" else (controller,)
    results = {}
    for key in keys:
        law = make_law(key)
        try:
            trace = simulate(law, stop_time=stop_time, step=step)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        results[law.name] = joint_figures(trace.time, trace.e, trace.tau, horizon)
    print(comparison_table(results, horizon))
    if json_file:
        write_json(json_file, results)
        print(f"wrote {json_file}")
    return 0


def cmd_build(out: str) -> int:
    from .build import build_all

    for path in build_all(out):
        print(path)
    return 0


def _parse_set(items: list[str]) -> dict:
    overrides = {}
    for item in items:
        ref, sep, text = item.partition("=")
        if not sep or "." not in ref:
            raise UsageError(f"--set {item!r} must look like instance.variable=value")
        low = text.strip().lower()
        if low in ("true", "false"):
            overrides[ref.strip()] = low == "true"
            continue
        try:
            value = int(text) if text.strip().lstrip("+-").isdigit() else float(text)
        except ValueError:
            raise UsageError(f"--set {item!r}: value {text!r} is not a number or true/false") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise UsageError(f"--set {item!r}: value must be finite")
        overrides[ref.strip()] = value
    return overrides


def cmd_run(system: str | None, controller: str, stop_time: float, step: float, set_: list[str], algorithm: str,
            output: str | None, output_interval: float | None, fmu_dir: str, horizon: float) -> int:
    from fmu_src.metrics import joint_figures

    from .build import FMUS, build_all
    from .master import Master
    from .recording import write_csv
    from .report import comparison_table
    from .system import paper_system

    if system is not None:
        raise UsageError("reading a SYSTEM file (SSP) is not available yet; run without SYSTEM for the paper's system")
    missing = [n for n in FMUS if not (Path(fmu_dir) / f"{n}.fmu").exists()]
    if missing:
        print(f"building the FMUs into {fmu_dir}/", file=sys.stderr)
        build_all(fmu_dir)
    sysdef = paper_system(controller, fmu_dir)
    sysdef.stop_time, sysdef.step = stop_time, step
    sysdef.parameters.update(_parse_set(set_))
    interval = 1
    if output_interval is not None:
        interval = round(output_interval / step)
        if interval < 1 or abs(interval * step - output_interval) > 1e-9 * output_interval:
            raise UsageError(f"--output-interval {output_interval:g} must be a whole multiple of --step {step:g}")
    with Master(sysdef, algorithm=algorithm) as master:
        try:
            result = master.run()
        except (CosimError, KeyboardInterrupt) as exc:
            partial = getattr(exc, "partial_result", None)
            if output and partial is not None and partial.rows:
                write_csv(output, partial.columns, partial.rows, interval)
                print(f"wrote {len(partial.rows)} rows up to t = {partial.rows[-1][0]:g} s to {output}", file=sys.stderr)
            raise
    if output:
        write_csv(output, result.columns, result.rows, interval)
        print(f"wrote {output}")
    time = result.column("time")
    error = list(zip(result.column("controller.e[1]"), result.column("controller.e[2]")))
    tau = list(zip(result.column("controller.tau[1]"), result.column("controller.tau[2]")))
    law = {"apidsm": "APIDSM", "itsm": "ITSM", "anftsm": "ANFTSM"}[controller]
    print(comparison_table({law: joint_figures(time, error, tau, min(horizon, stop_time))}, min(horizon, stop_time)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cosim", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("reference", help="monolithic reference run of the paper's scenario (no FMI)")
    p.add_argument("--controller", choices=CONTROLLERS + ("all",), default="all")
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=10.0, help="s (default 10)")
    p.add_argument("--step", type=_positive_float("--step"), default=1e-3, help="sampling period, s (default 1e-3)")
    p.add_argument("--horizon", type=_positive_float("--horizon"), default=2.0, help="IAE/ITAE horizon, s (default 2)")
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the figures as JSON")
    p.set_defaults(execute=cmd_reference)

    p = sub.add_parser("build", help="build TwoLinkArm.fmu and one controller FMU per law")
    p.add_argument("--out", default="dist", help="output folder (default dist/)")
    p.set_defaults(execute=cmd_build)

    p = sub.add_parser("run", help="co-simulate the paper's system (plant FMU + controller FMU)")
    p.add_argument("system", nargs="?", help="system file (SSP; not yet available)")
    p.add_argument("--controller", choices=CONTROLLERS, default="apidsm")
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=10.0, help="s (default 10)")
    p.add_argument("--step", type=_positive_float("--step"), default=1e-3, help="communication step, s (default 1e-3)")
    p.add_argument("--set", dest="set_", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                   help="override a parameter or start value, e.g. plant.m2=1.8 (repeatable)")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--output", metavar="FILE.csv", help="write every output at the communication points")
    p.add_argument("--output-interval", type=_positive_float("--output-interval"), help="record every H s (a multiple of --step)")
    p.add_argument("--horizon", type=_positive_float("--horizon"), default=2.0, help="IAE/ITAE horizon, s (default 2)")
    p.add_argument("--fmu-dir", default="dist", help="where the FMUs are (built there if missing; default dist/)")
    p.set_defaults(execute=cmd_run)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = vars(build_parser().parse_args(argv))
    execute = args.pop("execute")
    args.pop("command")
    try:
        return execute(**args)
    except CosimError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("cosim: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 1
