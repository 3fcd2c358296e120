"""`cosim sweep`: a parameter study of the paper's system or any system, every point a
co-simulation, on this machine's cores or a dask.distributed cluster."""
from __future__ import annotations

import os
import sys
import time

from ..master.files import check_folder, check_writable
from ..paper import FIGURE_FORMATS
from ..supervise import SIGNALS
from .common import (
    CONTROLLERS,
    HORIZON_HELP,
    UsageError,
    add_algorithm,
    add_fmi_version,
    add_fmu_dir,
    add_overrides,
    add_time_grid,
    checked_type,
    configure,
    counted,
    paper_system_in,
    positive_float,
    whole_count,
)


def register(sub) -> None:
    p = sub.add_parser("sweep", help="a parameter study: every combination of the values given (or a Latin hypercube), "
                                     "each point co-simulated, in parallel")
    p.add_argument("system", nargs="?", metavar="SYSTEM", help="an .ssp, an .ssd, a folder with one, or an .fmu (default: the paper's system)")
    p.add_argument("--vary", action="append", default=[], metavar="NAME=V1,V2,...|NAME=START:STOP:N|NAME=START:STOP", required=True,
                   help="a varied variable: its values (read as --set reads one), or N values from START to STOP (repeatable; every "
                        "combination is run), or with --samples the range START:STOP")
    p.add_argument("--samples", type=whole_count("--samples"), metavar="N",
                   help="N points of a Latin hypercube over the --vary ranges (each START:STOP) instead of every combination")
    p.add_argument("--seed", type=checked_type("--seed", int, "a whole number", "a whole number >= 0", lambda v: v >= 0), default=0,
                   help="seed of --samples (default 0): the same seed, the same points")
    p.add_argument("--controller", choices=CONTROLLERS, help="law of the built-in paper system (default apidsm)")
    add_time_grid(p)
    add_overrides(p)
    add_algorithm(p)
    p.add_argument("--metric", action="append", default=[], metavar="NAME",
                   help="what each point reports: paper (IAE, ITAE, TV of both joints; the paper system's default), final, max_abs "
                        "(of each recorded output; any other system's default); repeatable")
    p.add_argument("--record", action="append", metavar="PATTERN",
                   help="the outputs final and max_abs read, instance.variable patterns (default: every numeric output)")
    p.add_argument("--horizon", type=positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--workers", type=whole_count("--workers"), help="parallel processes (default: one per core; 1: this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--output", metavar="FILE.csv", help="write one row per point: the varied values, the results, error")
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the same rows as JSON")
    p.add_argument("--resume", action="store_true", help="keep the rows --output already holds and run only the missing points")
    p.add_argument("--plots", metavar="DIR", help="draw each result against the varied values into DIR")
    p.add_argument("--format", dest="figure_format", choices=FIGURE_FORMATS, default=FIGURE_FORMATS[0],
                   help=f"of the plots (default {FIGURE_FORMATS[0]})")
    p.add_argument("--dpi", type=whole_count("--dpi"), default=110, help="resolution of PNG plots (default 110)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_fmu_dir(p)
    add_fmi_version(p, "the paper system's FMUs", with_fmu_dir=True)
    p.set_defaults(execute=cmd_sweep)


def cmd_sweep(system: str | None, vary: list[str], samples: int | None, seed: int, controller: str | None, stop_time: float | None,
              step: float | None, set_: list[str], algorithm: str, metric: list[str], record: list[str] | None, horizon: float | None,
              workers: int | None, scheduler: str | None, output: str | None, json_file: str | None, resume: bool, plots: str | None,
              figure_format: str, dpi: int, quiet: bool, fmu_dir: str | None, fmi_version: int | None) -> int:
    import contextlib

    from ..master.progress import Progress
    from ..master.ssp import open_system
    from ..paper.sweeps import metrics_named
    from ..studies.distribute import Stop
    from ..studies.points import make_points, parse_vary
    from ..studies.study import Study
    from ..studies.table import Table
    from ..studies.table import resume as kept_rows
    from ..supervise import Interrupted

    if system is not None and (controller is not None or fmi_version is not None):
        raise UsageError("--controller and --fmi-version choose the built-in paper system; a SYSTEM file brings its own")
    if workers and scheduler:
        raise UsageError("--workers runs on this machine, --scheduler on a cluster: give one")
    if resume and not output:
        raise UsageError("--resume completes the file --output names: give --output")
    output_path = check_writable(output, "--output") if output else None
    json_path = check_writable(json_file, "--json") if json_file else None
    plots_path = check_folder(plots, "--plots") if plots else None
    varies = [parse_vary(item) for item in vary]
    with contextlib.ExitStack() as stack:
        sysdef = stack.enter_context(open_system(system)) if system else paper_system_in(controller or "apidsm", fmu_dir,
                                                                                        fmi_version=fmi_version)
        sysdef = configure(sysdef, stop_time, step, set_)
        _, points = make_points(varies, samples, seed)
        study = Study(sysdef, points, metrics_named(metric, sysdef, horizon), record, algorithm)
        kept = kept_rows(output_path, study.columns, study.varied, points) if resume else {}
        table = Table(output_path, study.columns, study.varied, points, kept)
        todo = len(points) - len(kept)
        where = f"on the dask scheduler {scheduler}" if scheduler else \
            _processes(min(workers or os.cpu_count() or 1, max(1, todo)))
        if kept:
            print(f"resuming: {len(kept)} of {counted(len(points), 'point')} already in {output_path}", file=sys.stderr)
        stop = Stop()
        began = time.perf_counter()
        with Progress(enabled=not quiet, label="points") as progress:
            def on_result(result):
                table.add(result)
                progress.update(len(table.rows) - len(kept), todo)

            SIGNALS.watch(stop)  # Ctrl-C, SIGTERM: the points under way finish, no other starts
            try:
                study.run(workers=workers, scheduler=scheduler, stop=stop, on_result=on_result, skip=set(kept))
            finally:
                SIGNALS.watch(None)
                table.write()
        elapsed = time.perf_counter() - began
    failed = sum(1 for cells in table.rows.values() if cells[-1])
    if json_path:
        table.write_json(json_path, table.complete)
    if output_path is None:
        print(table.text(), end="")
    done = len(table.rows) - len(kept)
    print(f"{counted(done, 'point')} run {where} in {elapsed:.1f} s; {len(table.rows)} of {len(points)} in the table"
          f"{f', {failed} failed (see their error)' if failed else ''}" + (f"; wrote {output_path}" if output_path else ""),
          file=sys.stderr if output_path is None else sys.stdout)
    if stop.reason:
        raise Interrupted(f"{stop.reason} after {len(table.rows)} of {len(points)} points"
                          + (f" (kept in {output_path}; --resume completes it)" if output_path else ""), SIGNALS.exit_code)
    if plots_path and table.rows:
        from ..paper.sweep_plots import write_plots

        for path in write_plots(table, plots_path, figure_format, dpi):
            print(f"wrote {path}")
    return 1 if failed else 0


def _processes(n: int) -> str:
    return "in this process" if n == 1 else f"in {n} processes"
