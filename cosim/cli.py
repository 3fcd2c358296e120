"""The `cosim` command line: one function per subcommand, flags one-to-one with its arguments.

Every user error ends in a one-line message on stderr and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import sys
from pathlib import Path

from .master.errors import CosimError, UsageError
from .master.files import check_folder, check_writable
from .paper.fmus import ALL as OUR_FMUS, CONTROLLER_FMUS, LABELS
from .supervise import Signals

SIGNALS = Signals()  # SIGINT and SIGTERM, for the whole command: they stop a run between two steps

CONTROLLERS = tuple(CONTROLLER_FMUS)


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line: 'cosim: error: ...'."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


class _Version(argparse.Action):
    """--version, looked up only when asked (importlib.metadata costs 20 ms at every start)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib.metadata import version

        print(f"cosim {version('apidsm-cosim')}")
        parser.exit(0)


def _checked(name: str, convert, kind: str, rule: str, holds):
    """An argparse type: ``convert`` the text, then require ``holds(value)``; one-line errors."""
    def parse(text: str):
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}") from None
        if not holds(value):
            raise argparse.ArgumentTypeError(f"{name} must be {rule}, got {text!r}")
        return value

    return parse


def _positive_float(name: str):
    return _checked(name, float, "a number", "a finite number > 0", lambda v: math.isfinite(v) and v > 0.0)


def _count(name: str):
    return _checked(name, int, "a whole number", "at least 1", lambda v: v >= 1)


def cmd_reference(controller: str, stop_time: float, step: float, horizon: float, json_file: str | None) -> int:
    from fmu_src.laws import make_law
    from fmu_src.metrics import joint_figures
    from fmu_src.reference import simulate

    from .paper.report import comparison_table, horizon_for, write_json

    horizon = horizon_for(horizon, 0.0, stop_time)
    json_path = check_writable(json_file, "--json") if json_file else None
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
    if json_path:
        write_json(json_path, results)
        print(f"wrote {json_path}")
    return 0


def cmd_build(out: str) -> int:
    from .toolchain.build import build_all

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


def _ensure_fmus(fmu_dir: str | None) -> list[Path]:
    from .toolchain.cache import ensure_fmus

    return ensure_fmus(fmu_dir)


def _paper_system(controller: str, fmu_dir: str):
    from .paper.system import paper_system

    return paper_system(controller, _ensure_fmus(fmu_dir)[0].parent)


def _configure(system, stop_time, step, set_):
    if stop_time is not None:
        system.stop_time = stop_time
    if step is not None:
        system.step = step
    system.parameters.update(_parse_set(set_))
    return system


def _interval_steps(output_interval: float | None, step: float) -> int:
    if output_interval is None:
        return 1
    interval = round(output_interval / step)
    if interval < 1 or abs(interval * step - output_interval) > 1e-9 * output_interval:
        raise UsageError(f"--output-interval {output_interval:g} must be a whole multiple of --step {step:g}")
    return interval


def _law_of(identifiers: dict) -> str | None:
    """The paper's name of the law the system's controller FMU implements ("APIDSM"), from its
    model identifier, or None when it is not one of ours."""
    identifier = identifiers.get("controller")
    return next((LABELS[law] for law, name in CONTROLLER_FMUS.items() if name == identifier), None)


def _wrote(writer, partial: bool) -> None:
    if writer is None:
        return
    if writer.written:
        what = f"wrote {writer.written} rows up to t = {writer.last_time} s to {writer.path}"
    else:
        what = f"wrote nothing to {writer.path}: no row was recorded"
    print(what, file=sys.stderr if partial else sys.stdout)


def _simulate(system, algorithm: str, record, quiet: bool, output: Path | None, interval: int,
              step_timeout: float | None = None, horizon: float | None = None, keep_rows: bool = False):
    """Run ``system`` under the command line's supervision: the rows stream to ``output`` (every
    ``interval``-th), the paper's figures over ``horizon`` are computed on the way when the
    controller's error and torque are recorded.  Returns (result, figures or None, {instance:
    model identifier}).

    A fault, Ctrl-C, SIGTERM or a step timeout still leaves ``output`` with every row recorded
    before it, and says how many."""
    from .master.execution import Master
    from .master.progress import Progress
    from .master.recording import CsvWriter
    from .paper.report import ClosedLoopFigures
    from .supervise import Interrupted, Watchdog

    with SIGNALS.deferred():  # not in the middle of loading the FMUs
        master = Master(system, algorithm=algorithm, record=record, watch_steps=step_timeout is not None)
    writer = CsvWriter(output, interval) if output else None
    figures = ClosedLoopFigures(horizon) if horizon is not None and ClosedLoopFigures.applies(master.columns) else None

    def on_timeout(instance, t):
        print(f"cosim: error: instance {instance!r}: fmi2DoStep from t = {t:.9g} s did not return within "
              f"--step-timeout {step_timeout:g} s", file=sys.stderr)
        if writer is not None:
            master.deliver()
            writer.close()
            _wrote(writer, partial=True)

    identifiers = {name: comp.md.coSimulation.modelIdentifier for name, comp in master.components.items()}
    with master, Progress(enabled=not quiet) as progress, Watchdog(master, step_timeout, on_timeout):
        SIGNALS.watch(master)
        try:
            result = master.run([o for o in (writer, figures, progress) if o is not None], keep_rows=keep_rows)
        except CosimError:
            _wrote(writer, partial=True)
            raise
        finally:
            SIGNALS.watch(None)
    if result.stop_requested:
        _wrote(writer, partial=True)
        raise Interrupted(result.stopped, SIGNALS.exit_code)
    if result.stopped:
        print(f"note: the run ended early: {result.stopped}", file=sys.stderr)
    _wrote(writer, partial=False)
    return result, (figures.figures() if figures is not None else None), identifiers


def cmd_run(system: str | None, controller: str, stop_time: float | None, step: float | None, set_: list[str],
            algorithm: str, output: str | None, output_interval: float | None, record: list[str], fmu_dir: str,
            horizon: float | None, quiet: bool, step_timeout: float | None) -> int:
    from .paper.report import comparison_table, horizon_for
    from .master.ssp import open_system

    if system is not None and controller is not None:
        raise UsageError("--controller chooses the law of the built-in paper system; a SYSTEM file brings its own")
    output_path = check_writable(output, "--output") if output else None
    with contextlib.ExitStack() as stack:
        sysdef = stack.enter_context(open_system(system)) if system else _paper_system(controller or "apidsm", fmu_dir)
        _configure(sysdef, stop_time, step, set_)
        interval = _interval_steps(output_interval, sysdef.step)
        window = horizon_for(horizon, sysdef.start_time, sysdef.stop_time)
        result, figures, identifiers = _simulate(sysdef, algorithm, record or None, quiet, output_path, interval, step_timeout, window)
    if figures is not None:
        print(comparison_table({_law_of(identifiers) or "controller": figures}, window))
    else:
        outputs = len(result.columns) - 1
        print(f"ran {result.count - 1} steps to t = {result.last_time:g} s; {outputs} {'output' if outputs == 1 else 'outputs'} recorded")
    return 0


def cmd_export(controller: str, out: str, stop_time: float | None, step: float | None, set_: list[str], fmu_dir: str) -> int:
    from .master.execution import Master
    from .master.ssp import write_ssp

    out_path = check_writable(out, "--out")
    system = _configure(_paper_system(controller, fmu_dir), stop_time, step, set_)
    with Master(system) as master:  # what a run checks before its first step, the FMUs' own checks included
        master.initialize()
    print(write_ssp(system, out_path, name=f"paper_{controller}"))
    return 0


HORIZON_HELP = "IAE/ITAE over [0, H] s, within the run (default 2, the paper's Table 3; the whole run if shorter)"


def _time_grid(p) -> None:
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), help="s (default: the system's; 10 for the paper)")
    p.add_argument("--step", type=_positive_float("--step"), help="communication step, s (default: the system's; 1e-3)")


def _overrides(p) -> None:
    p.add_argument("--set", dest="set_", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                   help="override a parameter or start value, e.g. plant.m2=1.8 (repeatable)")


def _step_timeout(p) -> None:
    p.add_argument("--step-timeout", type=_positive_float("--step-timeout"), metavar="SECONDS",
                   help="stop (exit code 124, results kept) if one fmi2DoStep takes longer (default: no limit)")


def _fmu_dir(p) -> None:
    p.add_argument("--fmu-dir", metavar="DIR", help="where our FMUs are: an existing folder, where they are built if missing "
                   "(default: built once per source version into the per-user cache, $XDG_CACHE_HOME or ~/.cache, /apidsm-cosim/)")


def _overrides_per_law(overrides: dict, fmu_dir: str) -> dict[str, dict]:
    """{law: its overrides}: a controller override goes to the laws whose FMU has that variable
    (a note names the others); one that no law has is refused before anything runs."""
    from fmpy import read_model_description

    folder = _ensure_fmus(fmu_dir)[0].parent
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
                step_timeout: float | None) -> int:
    from .paper.report import chattering_summary, comparison_table, horizon_for, write_json
    from .supervise import Interrupted

    json_path = check_writable(json_file, "--json") if json_file else None
    plots_path = check_folder(plots, "--plots") if plots else None
    per_law = _overrides_per_law(_parse_set(set_), fmu_dir)
    runs, figures = {}, {}
    label = None
    try:
        for controller in CONTROLLERS:
            label = LABELS[controller]
            system = _configure(_paper_system(controller, fmu_dir), stop_time, step, [])
            system.parameters.update(per_law[controller])
            window = horizon_for(horizon, system.start_time, system.stop_time)
            if not quiet:
                print(f"co-simulating {label} ...", file=sys.stderr)
            runs[label], figures[label], _ = _simulate(system, algorithm, None, quiet, None, 1, step_timeout, window, keep_rows=True)
    except (CosimError, Interrupted, KeyboardInterrupt):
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
        from .paper.plots import write_figures

        for path in write_figures(runs, plots_path, figure_format, dpi):
            print(f"wrote {path}")
    return 0


def _counted(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


def cmd_validate(fmus: list[str], fmu_dir: str, strict: bool) -> int:
    from .master.validate import problems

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


def cmd_host_env(fmu_dir: str, check: bool) -> int:
    from .toolchain.hostenv import base_python, import_check, native_environment, shell_lines

    try:
        env = native_environment()
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if sys.platform.startswith("linux"):
        print("# On Linux a native FMI host (OMSimulator's command line, Dymola, Simulink, a C program) needs")
        print("# nothing set: the FMUs load this libpython themselves (or the one APIDSM_COSIM_LIBPYTHON names).")
        print("# For unusual setups (a host that preloads Python itself), the equivalent environment:")
    else:
        print("# For a native FMI host (Simulink, Dymola, OMSimulator's command line, the FMI Compliance")
        print("# Checker): set these in the environment the tool starts from.")
    for line in shell_lines(env):
        print(line)
    print("# The FMUs import only the Python standard library; their model, glue and pythonfmu travel inside.")
    if not check:
        return 0
    if fmu_dir is None:
        fmus = _ensure_fmus(None)
    else:
        fmus = [f for f in (Path(fmu_dir).absolute() / f"{n}.fmu" for n in OUR_FMUS) if f.exists()]
        if not fmus:
            raise UsageError(f"no FMUs in {str(Path(fmu_dir).absolute())!r} to check; run cosim build --out there first (or leave --fmu-dir out)")
    failures = 0
    for fmu in fmus:
        problem = import_check(fmu)
        failures += problem is not None
        print(f"# check: {fmu.name} imports and instantiates in {base_python()} -I -S: {problem or 'ok'}")
    return 1 if failures else 0


def cmd_robustness(samples: int, seed: int, workers: int | None, scheduler: str | None, stop_time: float,
                   json_file: str | None, fmu_dir: str) -> int:
    import time

    from .paper.report import write_json
    from .paper.robustness import Stop, study, table, worst
    from .supervise import Interrupted

    json_path = check_writable(json_file, "--json") if json_file else None
    system = _paper_system("apidsm", fmu_dir)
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


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="cosim", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("reference", help="monolithic reference run of the paper's scenario (no FMI)")
    p.add_argument("--controller", choices=CONTROLLERS + ("all",), default="all")
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=10.0, help="s (default 10)")
    p.add_argument("--step", type=_positive_float("--step"), default=1e-3, help="sampling period, s (default 1e-3)")
    p.add_argument("--horizon", type=_positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the figures as JSON")
    p.set_defaults(execute=cmd_reference)

    p = sub.add_parser("build", help="build TwoLinkArm.fmu and one controller FMU per law")
    p.add_argument("--out", default="dist", help="output folder (default dist/)")
    p.set_defaults(execute=cmd_build)

    p = sub.add_parser("run", help="co-simulate the paper's system, or the system in an SSP file")
    p.add_argument("system", nargs="?", metavar="SYSTEM", help="a .ssp archive, a .ssd file or a folder with SystemStructure.ssd")
    p.add_argument("--controller", choices=CONTROLLERS, help="law of the built-in paper system (default apidsm)")
    _time_grid(p)
    _overrides(p)
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--output", metavar="FILE.csv", help="write the recorded outputs at the communication points")
    p.add_argument("--output-interval", type=_positive_float("--output-interval"), help="record every H s (a multiple of --step)")
    p.add_argument("--record", action="append", default=[], metavar="PATTERN",
                   help="record only outputs matching instance.variable patterns, e.g. 'plant.*' (repeatable)")
    p.add_argument("--horizon", type=_positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    _step_timeout(p)
    _fmu_dir(p)
    p.set_defaults(execute=cmd_run)

    p = sub.add_parser("validate", help="check FMUs: FMPy's validation plus ours; exit code = number of errors")
    p.add_argument("fmus", nargs="*", metavar="FMU", help="FMU files (default: the four built ones in --fmu-dir, with --strict)")
    p.add_argument("--strict", action="store_true", help="count the warnings (our recommendations beyond the standard) as errors")
    _fmu_dir(p)
    p.set_defaults(execute=cmd_validate)

    p = sub.add_parser("host-env", help="print what a native tool needs to load the FMUs here, and check it")
    p.add_argument("--no-check", dest="check", action="store_false", help="print only, do not check the FMUs import")
    _fmu_dir(p)
    p.set_defaults(execute=cmd_host_env)

    p = sub.add_parser("compare", help="co-simulate the three laws: Table 3, chattering, figures 4-13")
    _time_grid(p)
    _overrides(p)
    p.add_argument("--horizon", type=_positive_float("--horizon"), help=HORIZON_HELP)
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write the figures as JSON (same shape as cosim reference --json)")
    p.add_argument("--plots", metavar="DIR", help="write figures matching the paper's figures 4-13 into DIR")
    p.add_argument("--format", dest="figure_format", choices=("png", "pdf", "svg"), default="png", help="of the figures (default png)")
    p.add_argument("--dpi", type=_count("--dpi"), default=110, help="resolution of PNG figures (default 110)")
    p.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    p.add_argument("--quiet", action="store_true", help="no progress output")
    _step_timeout(p)
    _fmu_dir(p)
    p.set_defaults(execute=cmd_compare)

    p = sub.add_parser("robustness", help="APIDSM over random draws of the plant's uncertainty, in parallel")
    p.add_argument("--samples", type=_count("--samples"), default=20, help="number of draws (default 20)")
    p.add_argument("--seed", type=_checked("--seed", int, "a whole number", "a whole number >= 0", lambda v: v >= 0), default=0,
                   help="seed of the draws (default 0); results depend only on it")
    p.add_argument("--workers", type=_count("--workers"), help="parallel processes (default: one per core)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="run on a dask.distributed cluster, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--stop-time", type=_positive_float("--stop-time"), default=10.0, help="s (default 10, at least 10)")
    p.add_argument("--json", dest="json_file", metavar="FILE", help="write every sample's draws and figures as JSON")
    _fmu_dir(p)
    p.set_defaults(execute=cmd_robustness)

    p = sub.add_parser("export", help="write the paper's system as an SSP archive with the FMUs inside")
    p.add_argument("--controller", choices=CONTROLLERS, default="apidsm")
    p.add_argument("--out", required=True, metavar="FILE.ssp")
    _time_grid(p)
    _overrides(p)
    _fmu_dir(p)
    p.set_defaults(execute=cmd_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = vars(build_parser().parse_args(argv))
    execute = args.pop("execute")
    args.pop("command")
    from .supervise import Interrupted

    try:
        with SIGNALS:
            return execute(**args)
    except Interrupted as exc:
        print(f"cosim: {exc}", file=sys.stderr)
        return exc.code
    except CosimError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:
        print(f"cosim: {str(exc) or 'interrupted'}", file=sys.stderr)  # the exception itself is always true
        return SIGNALS.exit_code if SIGNALS.received else 130
    except BrokenPipeError:  # the reader went away (cosim ... | head): nothing more to say
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    except OSError as exc:
        print(f"cosim: error: {exc}", file=sys.stderr)
        return 1
    finally:  # a signal can land between a temporary folder's creation and the code that owns it
        from .master.archive import remove_all_temporary

        remove_all_temporary()
