"""The command line never loses a user's work: result paths checked before anything runs, the rows
streamed to a file that a reader sees whole or not at all, SIGTERM treated like Ctrl-C, messages
that count exactly what the file holds, result files with the umask's permissions, grid times
written as the decimals the step implies, one IAE/ITAE horizon rule in every command."""
import json
import os
import re
import shlex
import shutil
import signal
import stat
import subprocess
import sys
import time
from decimal import Decimal

import pytest
from fmpy.util import read_csv

pytestmark = pytest.mark.slow  # starts processes of its own




@pytest.mark.parametrize("args, words", [
    (["run", "--output", "nodir/x.csv"], "--output '{cwd}/nodir/x.csv': the folder '{cwd}/nodir' does not exist"),
    (["run", "--output", "."], "--output '{cwd}' is a folder; it must name a file"),
    (["compare", "--json", "nodir/x.json", "--plots", "figs"], "--json '{cwd}/nodir/x.json': the folder '{cwd}/nodir' does not exist"),
    (["compare", "--plots", "notes.txt"], "--plots '{cwd}/notes.txt' exists and is not a folder"),
    (["robustness", "--samples", "1", "--json", "nodir/r.json"], "--json '{cwd}/nodir/r.json': the folder '{cwd}/nodir' does not exist"),
    (["export", "--out", "nodir/p.ssp"], "--out '{cwd}/nodir/p.ssp': the folder '{cwd}/nodir' does not exist"),
    (["reference", "--json", "nodir/x.json"], "--json '{cwd}/nodir/x.json': the folder '{cwd}/nodir' does not exist"),
])
def test_a_result_path_that_cannot_be_written_is_refused_before_anything_runs(cosim, fmu_dir, tmp_path, args, words):
    (tmp_path / "notes.txt").write_text("mine")
    done = cosim(*args, "--fmu-dir", fmu_dir, cwd=tmp_path) if args[0] != "reference" else cosim(*args, cwd=tmp_path)
    assert done.returncode == 1 and done.stderr.strip() == "cosim: error: " + words.format(cwd=tmp_path), done.stderr
    assert "co-simulating" not in done.stderr and done.stdout == ""  # refused before the first run
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"] and (tmp_path / "notes.txt").read_text() == "mine"


def _wrote(err: str):
    """(rows, time text, path) of the message "wrote N rows up to t = T s to PATH"."""
    match = re.search(r"wrote (\d+) rows up to t = (\S+) s to (\S+)", err)
    assert match, err
    return int(match[1]), match[2], match[3]


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_stops_the_run_and_the_file_holds_exactly_the_rows_reported(start, fmu_dir, tmp_path, signum, code):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out.csv"
    out.write_text("the previous result\n")
    proc = start(["run", "--stop-time", "1000", "--output", "out.csv", "--output-interval", "0.25", "--quiet",
                  "--fmu-dir", fmu_dir], tmp_path, tmp)
    deadline = time.monotonic() + 3.0
    while time.monotonic() < deadline:  # while it runs, a reader sees the previous file, whole
        assert out.read_text() == "the previous result\n"
        time.sleep(0.2)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    name = signal.Signals(signum).name
    assert proc.returncode == code, err
    stopped_at = float(re.search(rf"interrupted \({name}\) at t = (\S+) s", err)[1])
    rows, last, path = _wrote(err)
    assert path == str(out)
    data = read_csv(str(out))
    lines = out.read_text().splitlines()
    assert len(data) == rows == len(lines) - 1 and rows > 4
    assert lines[-1].split(",")[0] == last and float(last) == pytest.approx(stopped_at, abs=1e-12)
    times = [line.split(",")[0] for line in lines[1:]]
    assert times[:-1] == [str(Decimal("0.25") * k).rstrip("0").rstrip(".") if k else "0" for k in range(rows - 1)]
    assert list(tmp.iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "tmp"]


def test_the_time_column_is_the_grid_decimal_and_the_last_row_is_always_written(cosim, fmu_dir, tmp_path):
    done = cosim("run", "--stop-time", "0.025", "--step", "0.001", "--output-interval", "0.01", "--output", "a.csv",
                 "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    times = [line.split(",")[0] for line in (tmp_path / "a.csv").read_text().splitlines()[1:]]
    assert times == ["0", "0.01", "0.02", "0.025"]
    assert _wrote(done.stdout) == (4, "0.025", str(tmp_path / "a.csv"))
    done = cosim("run", "--stop-time", "0.012", "--output", "b.csv", "--fmu-dir", fmu_dir, cwd=tmp_path)
    data = read_csv(str(tmp_path / "b.csv"))
    assert list(data["time"]) == [float(f"0.{k:03d}") if k else 0.0 for k in range(13)]  # df[df.time == 0.009] finds it
    assert (data["time"] == 0.009).sum() == 1


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640)])
def test_result_files_get_the_permissions_of_any_new_file(cosim, fmu_dir, tmp_path, umask, mode):
    assert cosim("run", "--stop-time", "0.01", "--output", "r.csv", "--fmu-dir", fmu_dir, cwd=tmp_path, umask=umask).returncode == 0
    assert cosim("reference", "--stop-time", "1", "--controller", "apidsm", "--json", "r.json", cwd=tmp_path, umask=umask).returncode == 0
    assert cosim("export", "--out", "r.ssp", "--fmu-dir", fmu_dir, cwd=tmp_path, umask=umask).returncode == 0
    for name in ("r.csv", "r.json", "r.ssp"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name


@pytest.mark.parametrize("command", [["run"], ["compare"], ["reference"]])
def test_one_horizon_rule_in_every_command(cosim, fmu_dir, tmp_path, command):
    extra = [] if command == ["reference"] else ["--fmu-dir", fmu_dir, "--quiet"]
    done = cosim(*command, "--stop-time", "1", "--horizon", "1.5", *extra, cwd=tmp_path)
    assert done.returncode == 1 and done.stderr.strip() == "cosim: error: --horizon 1.5 must lie within the run, in (0, 1] s (the stop time)"
    done = cosim(*command, "--stop-time", "1", *extra, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    head, rows = done.stdout.splitlines()[0], done.stdout.splitlines()[2:4]
    assert head.startswith("IAE and ITAE over [0, 1] s (the paper's Table 3 is over [0, 2] s: not compared)")
    assert all(row.split()[3:5] == ["-", "-"] for row in rows)  # no paper value, no diff, over another window


def test_a_comparison_stopped_by_ctrl_c_keeps_the_finished_laws_figures(cosim, start, fmu_dir, tmp_path):
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    proc = start(["compare", "--stop-time", "30", "--json", "c.json", "--plots", "figs", "--fmu-dir", fmu_dir], tmp_path, tmp)
    seen = ""
    while "co-simulating ITSM" not in seen:
        line = proc.stderr.readline()
        assert line, seen
        seen += line
    proc.send_signal(signal.SIGINT)
    _out, err = proc.communicate(timeout=60)
    err = seen + err
    assert proc.returncode == 130, err
    assert f"stopped during ITSM; wrote the figures of APIDSM to {tmp_path / 'c.json'}" in err
    assert f"no figures written to {tmp_path / 'figs'}" in err
    figures = json.loads((tmp_path / "c.json").read_text())
    assert list(figures) == ["APIDSM"]
    whole = cosim("compare", "--stop-time", "30", "--json", "w.json", "--quiet", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert whole.returncode == 0, whole.stderr
    assert json.loads((tmp_path / "w.json").read_text())["APIDSM"] == figures["APIDSM"]
    assert list(tmp.iterdir()) == [] and not (tmp_path / "figs").exists()


def test_a_comparison_under_a_step_timeout_gives_the_same_figures(cosim, fmu_dir, tmp_path):
    plain = cosim("compare", "--stop-time", "0.6", "--json", "a.json", "--quiet", "--fmu-dir", fmu_dir, cwd=tmp_path)
    watched = cosim("compare", "--stop-time", "0.6", "--json", "b.json", "--quiet", "--step-timeout", "30", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert plain.returncode == watched.returncode == 0, watched.stderr
    assert json.loads((tmp_path / "a.json").read_text()) == json.loads((tmp_path / "b.json").read_text())


def test_without_fmu_dir_the_fmus_are_built_once_into_the_per_user_cache(tmp_path):
    """The user's working folder stays theirs: nothing is written there but what they asked for."""
    work, cache = tmp_path / "work", tmp_path / "cache"
    work.mkdir()
    env = {**os.environ, "XDG_CACHE_HOME": str(cache)}
    first, again = (subprocess.run([sys.executable, "-m", "cosim", "run", "--stop-time", "0.01", "--quiet"], cwd=work, env=env,
                                   capture_output=True, text=True) for _ in range(2))
    assert first.returncode == again.returncode == 0, first.stderr
    digests, folder, unpacked = sorted((cache / "apidsm-cosim").iterdir())  # the master's C loop is the package's: nothing compiled
    assert digests.name == "digests" and [p.read_text() for p in digests.iterdir()] == [folder.name.removeprefix("fmus-")]
    assert folder.name.startswith("fmus-") and f"building the FMUs into {folder}/" in first.stderr
    assert unpacked.name == "unpacked" and len(list(unpacked.iterdir())) == 2  # plant and controller, extracted once
    assert "building" not in again.stderr and list(work.iterdir()) == []
    assert sorted(p.name for p in folder.glob("*.fmu")) == ["ANFTSMController.fmu", "APIDSMController.fmu", "ITSMController.fmu", "TwoLinkArm.fmu"]


@pytest.mark.skipif(os.geteuid() != 0 or not os.path.isdir("/proc/self"), reason="a folder that passes the check and refuses the file: /proc, as root")
def test_an_output_that_cannot_be_created_is_said_once_as_the_error_and_nothing_else(cosim, fmu_dir, tmp_path):
    done = cosim("run", "--stop-time", "0.01", "--output", "/proc/x.csv", "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 1 and done.stdout == ""
    assert done.stderr.strip().splitlines() == ["cosim: error: cannot write '/proc/x.csv': No such file or directory"]


def test_a_fmu_dir_that_does_not_exist_is_refused_not_created(cosim, tmp_path):
    done = cosim("run", "--stop-time", "0.01", "--fmu-dir", "no/such/dir", cwd=tmp_path)
    assert done.returncode == 1 and f"--fmu-dir '{tmp_path}/no/such/dir' is not a folder" in done.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, words", [
    (["--stop-time", "1e40"], "stop time 1e+40 is 1e+43 steps of 0.001 from 0.0: a run takes at most 2147483647 steps"),
    (["--set", "plant.m2=-1"], "parameter m2 = -1.0 violates the rule: must be > 0"),
    (["--stop-time", "0.0015"], "stop time 0.0015 is not a whole number of steps of 0.001 from 0.0"),
    (["--set", "controller.q[1]=5"], "cannot set 'controller.q[1]': it is an input connected to 'plant.q[1]'"),
])
def test_export_checks_what_a_run_would_check_and_writes_nothing_on_failure(cosim, fmu_dir, tmp_path, args, words):
    done = cosim("export", "--out", "e.ssp", *args, "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode == 1 and words in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert list(tmp_path.iterdir()) == []


def test_output_dash_writes_the_rows_alone_to_stdout_and_every_message_to_stderr(cosim, fmu_dir, tmp_path):
    common = ["run", "--stop-time", "0.05", "--quiet", "--fmu-dir", fmu_dir]
    to_file = cosim(*common, "--output", "r.csv", cwd=tmp_path)
    to_stdout = cosim(*common, "--output", "-", cwd=tmp_path)
    assert to_file.returncode == 0 and to_stdout.returncode == 0, to_stdout.stderr
    assert to_stdout.stdout == (tmp_path / "r.csv").read_text()
    assert "wrote 51 rows up to t = 0.05 s to standard output" in to_stdout.stderr and "IAE" in to_stdout.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]  # no file named "-"


@pytest.mark.parametrize("given", ["", " "])
def test_an_output_that_names_no_file_is_refused(cosim, fmu_dir, tmp_path, given):
    done = cosim("run", "--stop-time", "0.05", "--output", given, "--fmu-dir", fmu_dir, cwd=tmp_path)
    assert done.returncode != 0
    assert done.stderr.strip() == f"cosim: error: --output {given!r} names no file: give a path, or - for standard output"


@pytest.mark.parametrize("existing", [False, True])
def test_a_full_disk_while_the_rows_stream_leaves_no_partial_file_and_says_so(fmu_dir, tmp_path, existing):
    """A 200 KB file system (a tmpfs in a private mount namespace: root only), the default run's
    3 MB of rows: the error names the file and says what became of it; no temporary file stays;
    a file that was there is as it was."""
    if os.geteuid() != 0 or not shutil.which("unshare"):
        pytest.skip("a small file system of its own needs root and unshare")
    disk = tmp_path / "disk"
    disk.mkdir()
    prepare = "echo 'old content' > disk/x.csv && " if existing else ""
    script = (f"mount -t tmpfs -o size=200k none disk && {prepare}"
              f"{shlex.quote(sys.executable)} -m cosim run --quiet --output disk/x.csv --fmu-dir {shlex.quote(fmu_dir)}; "
              "echo exit=$?; ls -A disk; cat disk/x.csv 2>/dev/null")
    done = subprocess.run(["unshare", "-m", "--propagation", "private", "sh", "-c", script], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    path = f"{tmp_path}/disk/x.csv"
    fate = "is as it was before the run" if existing else "was not created"
    assert re.fullmatch(re.escape(f"cosim: error: cannot write {path!r}: No space left on device (after ") + r"\d+" +
                        re.escape(f" rows); nothing was kept: {path!r} {fate}"), done.stderr.strip()), done.stderr
    lines = done.stdout.splitlines()
    assert lines[0] != "exit=0" and lines[0].startswith("exit=")
    assert lines[1:] == (["x.csv", "old content"] if existing else [])  # and no hidden .x.csv.*.partial
