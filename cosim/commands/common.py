"""What the subcommands share: argument types with one-line errors, the options several take,
the FMUs and the paper's system, and a run under the command line's supervision."""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from ..master.errors import CosimError, UsageError
from ..master.typed import value_of
from ..supervise import SIGNALS
from ..toolchain.catalog import CONTROLLER_FMUS

CONTROLLERS = tuple(CONTROLLER_FMUS)


def checked_type(name: str, convert, kind: str, rule: str, holds):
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


def positive_float(name: str):
    return checked_type(name, float, "a number", "a finite number > 0", lambda v: math.isfinite(v) and v > 0.0)


def whole_count(name: str):
    return checked_type(name, int, "a whole number", "at least 1", lambda v: v >= 1)


def parse_set(items: list[str]) -> dict:
    """--set INSTANCE.VAR=VALUE items as overrides.  VALUE: true or false is a Boolean, a number a
    number, text in double quotes the String inside them ('m.s="3"' sets the text 3), and any
    other text a String; the variable's type then decides whether the value fits."""
    overrides = {}
    for item in items:
        ref, sep, text = item.partition("=")
        if not sep or "." not in ref:
            raise UsageError(f"--set {item!r} must look like instance.variable=value")
        overrides[ref.strip()] = value_of(text, f"--set {item!r}")
    return overrides


def fmus_in(fmu_dir: str | None, self_contained: bool = False, fmi_version: int | None = None) -> list[Path]:
    from ..toolchain.cache import ensure_fmus

    return ensure_fmus(fmu_dir, self_contained, fmi_version)


def paper_system_in(controller: str, fmu_dir: str, self_contained: bool = False, fmi_version: int | None = None):
    from ..paper.system import paper_system

    return paper_system(controller, fmus_in(fmu_dir, self_contained, fmi_version)[0].parent)


def configure(system, stop_time, step, set_, interface: list[str] = (), solver: list[str] = ()):
    """``system`` with the command line's time grid, overrides, interfaces and solvers."""
    system = system.override(stop_time=stop_time, step=step, parameters=parse_set(set_))
    if interface or solver:
        system = system.copy(interfaces={**system.interfaces, **dict(map(per_instance, interface))},
                             solvers={**system.solvers, **dict(map(per_instance, solver))})
    return system


def per_instance(text: str) -> tuple[str, str]:
    """``[INSTANCE=]VALUE`` as (instance, value), "*" (every component) without an instance."""
    instance, equals, value = text.partition("=")
    if not equals or ":" in instance:  # "cvode:rtol=1e-6" has no instance: its '=' is an option's
        return "*", text
    return instance, value


def interval_steps(output_interval: float | None, step: float) -> int:
    """The master's rule (master.execution.interval_steps), imported when a run needs it: the
    parser loads neither FMPy nor NumPy."""
    from ..master.execution import interval_steps as rule

    return rule(output_interval, step)


def say_written(writer, partial: bool) -> None:
    """Say what the result file holds: on stdout after a whole run, on stderr after a partial one
    or when the rows themselves went to stdout."""
    said = writer.summary() if writer is not None else None
    if said is not None:  # None: a failed write, whose error said what became of the file
        print(said, file=sys.stderr if partial or writer.streaming else sys.stdout)


def output_target(output: str | None, what: str = "--output"):
    """The --output argument as ResultFile takes it: None, sys.stdout for "-" (CSV), or a checked
    path whose suffix names a result format (.csv, .mat)."""
    from ..master import formats
    from ..master.files import check_writable

    if output is None:
        return None
    if output == "-":
        return sys.stdout
    if not output.strip():
        raise UsageError(f"{what} {output!r} names no file: give a path, or - for standard output")
    path = check_writable(output, what)
    formats.for_path(output, what)
    return path


def supervised_run(system, algorithm: str | None, record, quiet: bool, output: Path | None, interval: int,
                   step_timeout: float | None = None, keep_rows: bool = False, log_level: str | None = None, observers=()):
    """Run ``system`` under the command line's supervision: the rows stream to ``output`` (every
    ``interval``-th) and to ``observers`` (the paper's figures, for one: the caller's to give).
    Returns the master's Result.

    A fault, Ctrl-C, SIGTERM or a step timeout still leaves ``output`` with every row recorded
    before it, and says how many; an interruption raises Interrupted with the result so far.
    What the FMUs logged is shown on stderr as ``log_level`` (LOG_LEVELS) says, however the run
    ended."""
    from ..master.execution import Master
    from ..master.progress import Progress
    from ..master.recording import ResultFile
    from ..supervise import Interrupted, Watchdog

    level = log_level or ("none" if quiet else "warning")
    streaming = level == "all"
    with SIGNALS.deferred():  # not in the middle of loading the FMUs
        master = Master(system, algorithm=algorithm, record=record, watch_steps=step_timeout is not None,
                        on_message=_print_message if streaming else None)
    writer = ResultFile(output, interval) if output is not None else None

    def on_timeout(instance, t):
        print(f"cosim: error: instance {instance!r}: fmi2DoStep from t = {t:.9g} s did not return within "
              f"--step-timeout {step_timeout:g} s", file=sys.stderr)
        if writer is not None:
            master.deliver()
            writer.close()
            say_written(writer, partial=True)

    quoted = None  # (instance, text) of a message the run's error quotes whole: not said twice
    try:  # a bar and the messages of --log-level all would share stderr's line: the messages win
        with master, Progress(enabled=not (quiet or streaming)) as progress, Watchdog(master, step_timeout, on_timeout):
            SIGNALS.watch(master)
            try:
                result = master.run([o for o in (writer, *observers, progress) if o is not None], keep_rows=keep_rows)
            except CosimError as exc:
                quoted = (getattr(exc, "instance", None), getattr(exc, "detail", None))
                say_written(writer, partial=True)
                raise
            finally:
                SIGNALS.watch(None)
    finally:
        if not streaming and LOG_LEVELS[level] is not None:
            say_messages([m for m in master.messages(LOG_LEVELS[level]) if (m.instance, m.text) != quoted])
    if result.stop_requested:
        say_written(writer, partial=True)
        raise Interrupted(result.stopped, SIGNALS.exit_code, result)
    if result.stopped:
        print(f"note: the run ended early: {result.stopped}", file=sys.stderr)
    say_written(writer, partial=False)
    return result


LOG_LEVELS = {"none": None, "error": 3, "warning": 1, "all": 0}
"""--log-level: the least fmi2Status of the FMUs' messages shown (none: not one); "all" shows
every message as it comes, the others each distinct message once, with its count, after the run."""


def _print_message(instance: str, status: int, text: str) -> None:
    from ..master.modellog import line

    print(line(instance, status, text), file=sys.stderr, flush=True)


def say_messages(messages: list, most: int = 20) -> None:
    """The FMUs' distinct messages on stderr, at most ``most`` of them, and how many more there were."""
    for message in messages[:most]:
        print(message, file=sys.stderr)
    rest = sum(m.count for m in messages[most:])
    if rest:
        print(f"... and {counted(rest, 'more message')} (--log-level all shows every message as it comes)", file=sys.stderr)


HORIZON_HELP = "IAE/ITAE over [0, H] s, within the run (default 2, the paper's Table 3; the whole run if shorter)"


def add_time_grid(p) -> None:
    p.add_argument("--stop-time", type=positive_float("--stop-time"), help="s (default: the system's; 10 for the paper)")
    p.add_argument("--step", type=positive_float("--step"), help="communication step, s (default: the system's; 1e-3)")


def add_overrides(p) -> None:
    p.add_argument("--set", dest="set_", action="append", default=[], metavar="INSTANCE.VAR=VALUE",
                   help="override a parameter or start value, e.g. plant.m2=1.8 (repeatable): true/false, a number, or text; "
                        "text that looks like a number goes in double quotes, m.s='\"3\"'")


def algorithm_spec(text: str) -> str:
    """An argparse type: an algorithm's name with any options, checked (cosim.master.algorithms.make)."""
    from ..master.algorithms import make

    try:
        make(text, "--algorithm")
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_algorithm(p) -> None:
    from ..master.algorithms import DEFAULT, registry
    from ..master.plugins import options, summary

    said = [f"{name}{' (the default, unless the system names another)' if name == DEFAULT else ''}"
            f"{''.join(f'[:{option}=...]' for option in options(factory))}: {summary(factory)[0].lower()}{summary(factory)[1:]}"
            for name, factory in registry().items()]
    p.add_argument("--algorithm", type=algorithm_spec, metavar="NAME[:OPTION=VALUE...]", help="; ".join(said))


def interface_choice(text: str) -> str:
    """An argparse type: ``[INSTANCE=]cs|me``."""
    from ..master.component import INTERFACES

    if per_instance(text)[1] not in INTERFACES:
        raise argparse.ArgumentTypeError(f"{text!r}: the interface is one of {', '.join(INTERFACES)} (co-simulation, model "
                                         "exchange), for every component or as INSTANCE=me")
    return text


def solver_choice(text: str) -> str:
    """An argparse type: ``[INSTANCE=]NAME[:OPTION=VALUE...]``, the solver checked (cosim.master.solvers.make)."""
    from ..master.solvers import make

    try:
        make(per_instance(text)[1], "--solver")
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return text


def add_model_exchange(p) -> None:
    from ..master.plugins import options, summary
    from ..master.solvers import DEFAULT, registry

    p.add_argument("--interface", action="append", default=[], type=interface_choice, metavar="[INSTANCE=]cs|me",
                   help="run an FMU's co-simulation (cs) or model exchange (me) interface, every FMU's or INSTANCE's "
                        "(repeatable; default: co-simulation where the FMU offers it, else model exchange)")
    said = [f"{name}{' (the default)' if name == DEFAULT else ''}{''.join(f'[:{o}=...]' for o in options(factory))}: "
            f"{summary(factory)}" for name, factory in registry().items()]
    p.add_argument("--solver", action="append", default=[], type=solver_choice, metavar="[INSTANCE=]NAME[:OPTION=VALUE...]",
                   help="what integrates a model exchange FMU between communication points, every one's or INSTANCE's "
                        f"(repeatable): {'; '.join(said)}")


def add_log_level(p) -> None:
    p.add_argument("--log-level", choices=tuple(LOG_LEVELS), default=None,
                   help="the FMUs' messages shown on stderr: warning (the default; --quiet: none) and error show each distinct "
                        "message once with its count after the run; all shows every message as it comes, as FMPy's logger does")


def add_step_timeout(p) -> None:
    p.add_argument("--step-timeout", type=positive_float("--step-timeout"), metavar="SECONDS",
                   help="stop (exit code 124, results kept) if one fmi2DoStep takes longer (default: no limit)")


def add_fmu_dir(p) -> None:
    p.add_argument("--fmu-dir", metavar="DIR", help="where our FMUs are: an existing folder, where they are built if missing "
                   "(default: built once per source version into the per-user cache, $XDG_CACHE_HOME/apidsm-cosim/ "
                   "or ~/.cache/apidsm-cosim/)")


def add_fmi_version(p, what: str = "our FMUs", with_fmu_dir: bool = False) -> None:
    """--fmi-version; ``with_fmu_dir``: beside --fmu-dir, whose FMUs say their own when it is not given (None)."""
    if with_fmu_dir:
        p.add_argument("--fmi-version", type=int, choices=(2, 3), default=None,
                       help=f"the FMI standard of {what}: 2 (FMI 2.0) or 3 (FMI 3.0); default: that of the FMUs in --fmu-dir, else 2")
    else:
        p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                       help=f"the FMI standard of {what}: 2 (FMI 2.0, the default) or 3 (FMI 3.0)")


def add_self_contained(p) -> None:
    p.add_argument("--self-contained", action="store_true",
                   help="FMUs that carry their own Python (the build's libpython and the standard-library modules they "
                        "import, or with --target-python another machine's; python.org's on Windows), for machines with no "
                        "CPython 3.10+")


def add_target(p, what: str) -> None:
    """--arch and --target-python: the Linux machine ``what`` (the FMUs run on)."""
    from ..toolchain.shim import ARCHITECTURES

    p.add_argument("--arch", choices=ARCHITECTURES, default=None,
                   help=f"the Linux architecture {what} (default: this machine's for FMI 2.0, whose binaries/linux64 "
                        "holds one; every one for FMI 3.0, each in its folder)")
    p.add_argument("--target-python", metavar="LIBPYTHON",
                   help="with --self-contained and --arch: the CPython of the target machine carried, as its shared library "
                        "(libpython3.X.so.1.0; its standard library is the lib/python3.X above it), e.g. from a board's root file system")


def counted(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"
