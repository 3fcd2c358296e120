"""The `cosim` command line: one function per subcommand, flags one-to-one with its arguments.

Every user error ends in a one-line message on stderr and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import math
import sys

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
