"""How the command line's process ends (cosim.cli.run): the exit status of the command, the atexit
handlers run, a thread still alive is waited for, and a reader that goes away is exit status 141
without a traceback.  The quick exit skips only the interpreter's teardown of its modules."""
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.slow  # starts processes of its own


def python(code: str, cwd, **kwargs):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, cwd=cwd, **kwargs)


def test_the_quick_exit_runs_the_atexit_handlers_and_keeps_the_commands_status(fmu_dir, tmp_path):
    for argv, status in ((["run", "--stop-time", "0.001", "--quiet", "--fmu-dir", fmu_dir], 0),
                         (["run", "--stop-time", "0.0015", "--fmu-dir", fmu_dir], 1)):
        done = python(f"""
            import atexit, sys
            atexit.register(lambda: open("atexit.txt", "a").write("ran\\n"))
            sys.argv = ["cosim", *{argv!r}]
            from cosim.cli import run
            run()
            """, tmp_path)
        assert done.returncode == status, done.stderr
    assert (tmp_path / "atexit.txt").read_text() == "ran\nran\n"


def test_a_thread_still_alive_is_waited_for(fmu_dir, tmp_path):
    done = python(f"""
        import sys, threading, time
        def late():
            time.sleep(0.5)
            open("thread.txt", "w").write("finished")
        threading.Thread(target=late).start()
        sys.argv = ["cosim", "run", "--stop-time", "0.001", "--quiet", "--fmu-dir", {fmu_dir!r}]
        from cosim.cli import run
        run()
        """, tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "thread.txt").read_text() == "finished"


def test_a_reader_that_goes_away_is_status_141_without_a_traceback(tmp_path):
    writer = subprocess.Popen([sys.executable, "-m", "cosim", "reference", "--controller", "apidsm", "--stop-time", "0.5"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    writer.stdout.close()  # the reader is gone before the table is written (`cosim ... | true`)
    status = writer.wait(timeout=120)
    err = writer.stderr.read().decode()
    assert status == 141, err
    assert "Traceback" not in err and "Exception ignored" not in err, err


def test_the_command_lines_parser_loads_neither_fmpy_nor_numpy():
    """Every command pays for what building the parser imports: no FMPy, no NumPy (70-90 ms)."""
    import subprocess
    import sys

    code = "import sys, cosim.cli; cosim.cli.build_parser(); print(sorted(m for m in ('fmpy', 'numpy', 'zipfile') if m in sys.modules))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_a_commands_parser_imports_no_other_subcommand_and_help_still_lists_them_all():
    """`cosim run ...` builds run's options only (the other nine modules: 6 ms of every start)."""
    import subprocess
    import sys

    code = ("import sys, cosim.cli; p = cosim.cli.build_parser(sys.argv[1:]); "
            "print(sorted(m.rsplit('.', 1)[1] for m in sys.modules if m.startswith('cosim.commands.') and m != 'cosim.commands.common'))")
    from cosim.commands import MODULES

    every = str(sorted(MODULES.values()))  # --help, a misspelt command, none: all of them
    assert len(MODULES) == 11 and "build_fmu" in every
    for argv, loaded in ((["run", "--stop-time", "1"], "['run']"), (["sweep"], "['sweep']"), (["host-env"], "['host_env']"),
                         (["build-fmu", "x.py"], "['build_fmu']"), (["--help"], None), (["rnu"], None), ([], None)):
        done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == (loaded or every), argv
