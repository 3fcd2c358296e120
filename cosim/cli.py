"""The `cosim` command line: each subcommand registers its parser (cosim/commands/); this module
owns the process: signals, messages and exit codes.

Every user error ends in a one-line message on stderr and a non-zero exit, never a traceback.
"""
from __future__ import annotations

import argparse
import atexit
import os
import re
import sys
import threading

from .commands import commands
from .master.errors import CosimError
from .supervise import SIGNALS


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line: 'cosim: error: ...', naming the option once
    ("--step must be ...", not argparse's "argument --step: --step must be ...")."""

    def error(self, message: str):
        message = re.sub(r"^argument (\S+): \1 ", r"\1 ", message)
        self.exit(2, f"{self.prog}: error: {message}\n")


class _Version(argparse.Action):
    """--version, looked up only when asked (importlib.metadata costs 20 ms at every start)."""

    def __init__(self, option_strings, dest, **kwargs):
        super().__init__(option_strings, dest, nargs=0, default=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None):
        from importlib.metadata import version

        print(f"cosim {version('apidsm-cosim')}")
        parser.exit(0)


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser of the command line ``argv`` names: with only its subcommand's options when it
    names one (the others' modules are not even imported: 6 ms of every start), else with all
    (--help, a misspelt command)."""
    parser = _Parser(prog="cosim", description="Co-simulate the APIDSM robot controller of Liang et al. (2022) and the laws it is "
                     "compared with, as FMI 2.0 and 3.0 FMUs: the paper's scenario, Table 3, figures, parameter sweeps, robustness; and any FMI 2.0 "
                     "or 3.0 co-simulation FMU or SSP system.")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    named = next((word for word in (sys.argv[1:] if argv is None else argv) if not word.startswith("-")), None)
    for command in commands(named):
        command.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = vars(build_parser(argv).parse_args(argv))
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


def run() -> None:
    """The console script (and ``python -m cosim``): main(), then a quick exit.

    Once a command has returned, everything it used is closed: its files, its FMUs freed and their
    libraries unloaded (FMPy unloads them in fmi2FreeInstance).  What is left is the interpreter
    tearing down its modules and collecting their garbage, about 20 ms here, a tenth of a short
    run.  So the streams are flushed, the atexit handlers run (logging's flush, the finalizers of
    temporary folders), and the process ends.  Only when no other thread is alive: one that is
    would be joined by a normal exit."""
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except BrokenPipeError:
            code = code or 141
        except (OSError, ValueError):
            pass
    finish = getattr(atexit, "_run_exitfuncs", None)
    if finish is None or threading.active_count() > 1:
        raise SystemExit(code)
    finish()
    os._exit(code)
