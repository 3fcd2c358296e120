"""`cosim run`: the paper's system, or any SSP system, co-simulated."""
from __future__ import annotations

import contextlib
import sys

from ..toolchain.catalog import LABELS
from .common import (
    CONTROLLERS,
    HORIZON_HELP,
    UsageError,
    add_algorithm,
    add_fmi_version,
    add_fmu_dir,
    add_log_level,
    add_model_exchange,
    add_overrides,
    add_step_timeout,
    add_time_grid,
    configure,
    counted,
    interval_steps,
    output_target,
    paper_system_in,
    positive_float,
    supervised_run,
)


def register(sub) -> None:
    p = sub.add_parser("run", help="co-simulate the paper's system, or the system in an SSP file")
    p.add_argument("system", nargs="?", metavar="SYSTEM",
                   help="an .fmu (run alone, as fmpy.simulate_fmu runs it), a .ssp archive, a .ssd file or a folder with SystemStructure.ssd "
                        "(default: the paper's system)")
    p.add_argument("--controller", choices=CONTROLLERS, help="law of the built-in paper system (default apidsm)")
    add_time_grid(p)
    add_overrides(p)
    add_algorithm(p)
    add_model_exchange(p)
    p.add_argument("--output", metavar="FILE", help="write the recorded outputs at the communication points, in the format the "
                   "suffix names: .csv, or .mat (the Dymola/OpenModelica result file); - for CSV on standard output")
    p.add_argument("--output-interval", type=positive_float("--output-interval"), metavar="H",
                   help="record every H s, a whole multiple of --step (default: every step; the last row always)")
    p.add_argument("--record", action="append", default=[], metavar="PATTERN",
                   help="record only outputs matching instance.variable patterns, e.g. 'plant.*' (repeatable)")
    p.add_argument("--plot", metavar="FILE.png|svg|pdf", help="plot the recorded outputs over time, a panel per variable")
    p.add_argument("--horizon", type=positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar, none of the FMUs' messages")
    add_log_level(p)
    add_step_timeout(p)
    add_fmu_dir(p)
    add_fmi_version(p, "the paper system's FMUs", with_fmu_dir=True)
    p.set_defaults(execute=cmd_run)


def cmd_run(system: str | None, controller: str, stop_time: float | None, step: float | None, set_: list[str],
            algorithm: str | None, output: str | None, output_interval: float | None, record: list[str], fmu_dir: str,
            horizon: float | None, quiet: bool, step_timeout: float | None, fmi_version: int | None = None, plot: str | None = None,
            log_level: str | None = None, interface: list[str] = (), solver: list[str] = ()) -> int:
    from ..master.ssp import open_system
    from ..paper.report import ClosedLoopFigures, comparison_table, horizon_for
    from ..paper.system import law_of
    from ..supervise import Interrupted

    if system is not None and controller is not None:
        raise UsageError("--controller chooses the law of the built-in paper system; a SYSTEM file brings its own")
    if system is not None and fmi_version is not None:
        raise UsageError("--fmi-version chooses the FMUs of the built-in paper system; a SYSTEM file brings its own")
    from .plot import check_target, plot_run

    output_path = output_target(output)
    plot_path = check_target(plot)
    say = sys.stderr if output == "-" else sys.stdout  # the rows alone on stdout
    with contextlib.ExitStack() as stack:
        sysdef = stack.enter_context(open_system(system)) if system else paper_system_in(controller or "apidsm", fmu_dir, fmi_version=fmi_version)
        sysdef = configure(sysdef, stop_time, step, set_, interface, solver)
        interval = interval_steps(output_interval, sysdef.step)
        window = horizon_for(horizon, sysdef.start_time, sysdef.stop_time)
        law = law_of(sysdef)  # the paper's system gets the paper's figures, when its error and torque are recorded
        paper = ClosedLoopFigures(window) if law is not None else None
        try:
            result = supervised_run(sysdef, algorithm, record or None, quiet, output_path, interval, step_timeout,
                                    keep_rows=plot_path is not None, log_level=log_level, observers=[paper] if paper else [])
        except Interrupted as exc:  # what the run computed before it is shown
            partial = paper.partial(exc.result.last_time) if paper is not None and exc.result is not None else None
            if partial is not None:
                computed, covered = partial
                print(comparison_table({LABELS[law]: computed}, covered, window=window), file=say)
            raise
    if plot_path is not None:  # the rows --output-interval keeps, the last in any case
        from ..master.execution import EveryNth

        kept = EveryNth(interval)
        shown = kept.take(result.rows)[1] + ([kept.held[1]] if kept.held else [])
        print(f"plotted {len(result.columns) - 1} outputs to {plot_run(result.columns, shown, plot_path, result.units)}", file=say)
    figures = paper.figures() if paper is not None else None
    if figures is not None:
        print(comparison_table({LABELS[law]: figures}, window), file=say)
    else:
        told = f" with {sysdef.algorithm} (the system's algorithm)" if algorithm is None and sysdef.algorithm is not None else ""
        print(f"ran {counted(result.count - 1, 'step')} to t = {result.last_time:g} s{told}; "
              f"{counted(len(result.columns) - 1, 'output')} recorded", file=say)
        if result.last_row is not None:
            _final_values(result, say, kept=output is not None)
    return 0


def _final_values(result, say, kept: bool, most: int = 20) -> None:
    """The recorded outputs' values at the end of the run (at most ``most``), and where the rest is."""
    pairs = list(zip(result.columns[1:], result.last_row[1:]))
    width = max((len(name) for name, _ in pairs[:most]), default=0)
    print(f"at t = {result.last_time:g} s:", file=say)
    for name, value in pairs[:most]:
        text = repr(value) if isinstance(value, float) else bytes(value).hex() if isinstance(value, (bytes, bytearray)) else str(value)
        print(f"  {name:<{width}}  {text}", file=say)
    if len(pairs) > most:
        print(f"  ... and {counted(len(pairs) - most, 'output')} more", file=say)
    if not kept:
        print("every row: --output FILE.csv or FILE.mat (or --output - for standard output)", file=say)
