"""`cosim compare`: the three laws co-simulated: Table 3, chattering, figures 4-13."""
from __future__ import annotations

import sys

from ..master.errors import CosimError
from ..master.files import check_folder, check_writable
from ..paper import FIGURE_FORMATS
from ..toolchain.catalog import LABELS
from .common import (
    CONTROLLER_FMUS,
    CONTROLLERS,
    HORIZON_HELP,
    UsageError,
    add_algorithm,
    add_fmi_version,
    add_fmu_dir,
    add_overrides,
    add_step_timeout,
    add_time_grid,
    configure,
    fmus_in,
    paper_system_in,
    parse_set,
    positive_float,
    supervised_run,
    whole_count,
)


def register(sub) -> None:
    p = sub.add_parser("compare", help="co-simulate the three laws: Table 3, chattering, figures 4-13")
    add_time_grid(p)
    add_overrides(p)
    p.add_argument("--horizon", type=positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the figures as JSON (same shape as cosim reference --json)")
    p.add_argument("--plots", metavar="DIR", help="write figures matching the paper's figures 4-13 into DIR")
    p.add_argument("--format", dest="figure_format", choices=FIGURE_FORMATS, default=FIGURE_FORMATS[0], help=f"of the figures (default {FIGURE_FORMATS[0]})")
    p.add_argument("--dpi", type=whole_count("--dpi"), default=110, help="resolution of PNG figures (default 110)")
    add_algorithm(p)
    p.add_argument("--quiet", action="store_true", help="no progress output")
    add_step_timeout(p)
    add_fmu_dir(p)
    add_fmi_version(p, "the paper system's FMUs", with_fmu_dir=True)
    p.set_defaults(execute=cmd_compare)


def _overrides_per_law(overrides: dict, fmu_dir: str, fmi_version: int | None = None) -> dict[str, dict]:
    """{law: its overrides}: a controller override goes to the laws whose FMU has that variable
    (a note names the others); one that no law has is refused before anything runs."""
    from fmpy import read_model_description

    folder = fmus_in(fmu_dir, fmi_version=fmi_version)[0].parent
    names = {law: {v.name for v in read_model_description(str(folder / f"{CONTROLLER_FMUS[law]}.fmu")).modelVariables}
             for law in CONTROLLERS}
    per_law = {law: {} for law in CONTROLLERS}
    for ref, value in overrides.items():
        instance, _, variable = ref.partition(".")
        having = [law for law in CONTROLLERS if instance != "controller" or variable in names[law]]
        if not having:
            raise UsageError(f"--set {ref}: no law's controller has a variable {variable!r}")
        if len(having) < len(CONTROLLERS):
            lacking = [LABELS[law] for law in CONTROLLERS if law not in having]
            print(f"note: --set {ref} applies to {', '.join(LABELS[law] for law in having)} only;"
                  f" {', '.join(lacking)} {'has' if len(lacking) == 1 else 'have'} no variable {variable!r}", file=sys.stderr)
        for law in having:
            per_law[law][ref] = value
    return per_law


def cmd_compare(stop_time: float | None, step: float | None, set_: list[str], horizon: float | None, json_file: str | None,
                plots: str | None, figure_format: str, dpi: int, algorithm: str, fmu_dir: str, quiet: bool,
                step_timeout: float | None, fmi_version: int | None = None) -> int:
    from ..paper.report import ClosedLoopFigures, chattering_summary, comparison_table, horizon_for, write_json
    from ..supervise import Interrupted

    json_path = check_writable(json_file, "--json") if json_file else None
    plots_path = check_folder(plots, "--plots") if plots else None
    per_law = _overrides_per_law(parse_set(set_), fmu_dir, fmi_version)
    runs, figures = {}, {}
    label = None
    try:
        for controller in CONTROLLERS:
            label = LABELS[controller]
            system = configure(paper_system_in(controller, fmu_dir, fmi_version=fmi_version), stop_time, step, [])
            system.parameters.update(per_law[controller])
            window = horizon_for(horizon, system.start_time, system.stop_time)
            if not quiet:
                print(f"co-simulating {label} ...", file=sys.stderr)
            paper = ClosedLoopFigures(window)
            runs[label] = supervised_run(system, algorithm, None, quiet, None, 1, step_timeout, keep_rows=True, observers=[paper])
            figures[label] = paper.figures()
    except (CosimError, Interrupted, KeyboardInterrupt):
        if figures:  # the laws that finished
            print(comparison_table(figures, window))
        if json_path and figures:
            write_json(json_path, figures)
            print(f"stopped during {label}; wrote the figures of {', '.join(figures)} to {json_path}", file=sys.stderr)
        if plots_path:
            print(f"stopped during {label}; no figures written to {plots_path} (they need all three laws)", file=sys.stderr)
        raise
    print(comparison_table(figures, window))
    print(chattering_summary(figures))
    if json_path:
        write_json(json_path, figures)
        print(f"wrote {json_path}")
    if plots_path:
        from ..paper.plots import write_figures

        for path in write_figures(runs, plots_path, figure_format, dpi):
            print(f"wrote {path}")
    return 0
