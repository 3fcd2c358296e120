"""What a model says reaches the user of the master: carol's Talker (Python's logging inside a
pythonfmu model, built by cosim build-fmu) warns at every step where its input is above 1 and logs
an error above 2.  `cosim run` shows each distinct message once with the instance's name and its
count after the run, `--log-level all` every message as it comes, `--quiet` and `--log-level
none` none; cosim.simulate tells the `cosim.fmu` logger and keeps them on its result."""
import logging
from pathlib import Path

import pytest

import cosim as cosim_api  # the fixture `cosim` is the command line
from cosim.master.errors import FMUError
from cosim.toolchain.user import build_user_fmu

pytestmark = pytest.mark.slow  # builds an FMU, starts processes

USERS = Path(__file__).parent / "users"
CAROL = USERS / "carol"
WARNED = "Talker: warning: u = 1.5 is above 1 (300 times)"


@pytest.fixture(scope="module", params=(2, 3), ids=("FMI 2.0", "FMI 3.0"))
def talker(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"talker{request.param}")
    return build_user_fmu(CAROL / "Talker.py", [CAROL / "checks.py"], out, fmi_version=request.param)


def run(cosim_cli, talker, tmp_path, *args):
    proc = cosim_cli("run", talker, "--stop-time", "0.3", "--step", "1e-3", *args, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_run_shows_each_warning_once_with_its_instance_and_count(cosim, talker, tmp_path):
    proc = run(cosim, talker, tmp_path, "--set", "Talker.u=1.5")
    assert proc.stderr.splitlines() == [WARNED], proc.stderr
    assert "ran 300 steps" in proc.stdout


def test_a_python_error_record_is_a_warning_and_quiet_shows_none(cosim, talker, tmp_path):
    both = run(cosim, talker, tmp_path, "--set", "Talker.u=2.5")
    # an ERROR record is a message of status Warning: the call goes on (cosim/runtime/fmi_logging.py)
    assert both.stderr.splitlines() == ["Talker: warning: u = 2.5 is above 1 (300 times)",
                                        "Talker: warning: u = 2.5 is above 2 (300 times)"], both.stderr
    assert run(cosim, talker, tmp_path, "--set", "Talker.u=2.5", "--log-level", "error").stderr == ""
    for quiet in (("--quiet",), ("--log-level", "none")):
        assert run(cosim, talker, tmp_path, "--set", "Talker.u=2.5", *quiet).stderr == ""


def test_errors_of_an_fmu_and_at_most_twenty_distinct_messages(cosim, toy_fmus, tmp_path):
    """Chatty says something new at each step, at fmi2Error with level=3 (its steps still
    answer fmi2OK)."""
    said = run(cosim, toy_fmus["Chatty"], tmp_path, "--set", "Chatty.level=3", "--stop-time", "0.1", "--log-level", "error")
    lines = said.stderr.splitlines()
    # its set-up said at OK (the level is set after it), then a message of its own at each of the 100 steps
    assert lines[:20] == [f"Chatty: error: step {k} at t = {k / 1000:g} s: 100% said" for k in range(20)], said.stderr
    assert lines[20:] == ["... and 80 more messages (--log-level all shows every message as it comes)"]
    warned = run(cosim, toy_fmus["Chatty"], tmp_path, "--set", "Chatty.level=1", "--stop-time", "0.1", "--log-level", "error")
    assert warned.stderr == ""


def test_log_level_all_shows_every_message_as_it_comes_ok_ones_too(cosim, talker, tmp_path):
    proc = run(cosim, talker, tmp_path, "--set", "Talker.u=1.5", "--stop-time", "0.003", "--log-level", "all")
    lines = proc.stderr.splitlines()
    assert lines.count("Talker: warning: u = 1.5 is above 1") == 3, proc.stderr
    assert "Talker: ok: u = 1.5" in lines  # an INFO record, at fmi2OK
    assert not any("times)" in line for line in lines)  # no summary after the stream


def test_simulate_tells_an_fmi_error_at_error(toy_fmus, caplog):
    with caplog.at_level(logging.WARNING, logger="cosim.fmu"):
        cosim_api.simulate(str(toy_fmus["Chatty"]), stop_time=0.002, step=1e-3, parameters={"Chatty.level": 3}, progress=False)
    assert [(r.levelname, r.getMessage()) for r in caplog.records if r.name == "cosim.fmu"] == [
        ("ERROR", "Chatty: error: step 0 at t = 0 s: 100% said"), ("ERROR", "Chatty: error: step 1 at t = 0.001 s: 100% said")]


def test_a_failed_runs_messages_are_shown_before_its_error(cosim, talker, tmp_path):
    proc = cosim("run", talker, "--stop-time", "0.3", "--set", "Talker.u=1.5", cwd=tmp_path)
    assert proc.returncode == 0
    failed = cosim("run", talker, "--stop-time", "0.3", "--set", "Talker.u=-1", cwd=tmp_path)
    assert failed.returncode != 0
    lines = failed.stderr.splitlines()
    assert lines[-1].startswith("cosim: error: instance 'Talker'") and "u = -1.0 is negative" in lines[-1], failed.stderr
    assert any(line.startswith("Talker: error: ") and "ValueError: u = -1.0 is negative" in failed.stderr for line in lines[:-1])


def test_simulate_tells_the_logger_once_each_and_keeps_them_on_the_result(talker, caplog):
    with caplog.at_level(logging.WARNING, logger="cosim.fmu"):
        result = cosim_api.simulate(str(talker), stop_time=0.3, step=1e-3, parameters={"Talker.u": 2.5}, progress=False)
    assert [(r.levelname, r.getMessage()) for r in caplog.records if r.name == "cosim.fmu"] == [
        ("WARNING", "Talker: warning: u = 2.5 is above 1 (300 times)"), ("WARNING", "Talker: warning: u = 2.5 is above 2 (300 times)")]
    assert [(m.instance, m.level, m.text, m.count) for m in result.messages] == [
        ("Talker", "warning", "u = 2.5 is above 1", 300), ("Talker", "warning", "u = 2.5 is above 2", 300)]
    quiet = cosim_api.simulate(str(talker), stop_time=0.3, step=1e-3, progress=False)
    assert quiet.messages == ()


@pytest.fixture(scope="module")
def helpless(tmp_path_factory):
    """alice's Scaler built with its helper module, then the helper taken out of the FMU: a model
    whose import fails in every host, fmi2Instantiate returning NULL.  Its script is alice's with
    a line more, so that its modules' names (a digest of its sources) are its own: an FMU of the
    same sources run before in this process would have left its helper there under them."""
    import shutil
    import zipfile

    out = tmp_path_factory.mktemp("helpless")
    alice = shutil.copytree(USERS / "alice", out / "alice")
    (alice / "Scaler.py").write_text((alice / "Scaler.py").read_text() + "# helpless: its helper module is taken out\n")
    built = build_user_fmu(alice / "Scaler.py", [alice / "model.py", alice / "offset.txt"], out / "whole")
    target = out / "Scaler.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            if "/model." not in item.filename and "/model.cpython" not in item.filename:
                dst.writestr(item, src.read(item))
    return target


REASON = "fmi2Instantiate: the slave raised ModuleNotFoundError: No module named"


def test_a_failed_instantiation_names_what_the_fmu_logged_in_run_validate_and_the_api(cosim, helpless, tmp_path):
    failed = cosim("run", helpless, "--quiet", cwd=tmp_path)
    assert failed.returncode == 1 and failed.stderr.count("\n") == 1, failed.stderr
    assert failed.stderr.startswith(f"cosim: error: instance 'Scaler': fmi2Instantiate returned NULL at t = 0 s: {REASON}"), failed.stderr
    shown = cosim("run", helpless, cwd=tmp_path)  # without --quiet, the FMU's message with its traceback above the error
    assert f"Scaler: error: {REASON}" in shown.stderr and "Traceback (most recent call last):" in shown.stderr

    checked = cosim("validate", helpless, cwd=tmp_path)
    assert f"  - error: instance 'Scaler': fmi2Instantiate returned NULL at t = 0 s: {REASON}" in checked.stdout, checked.stdout
    assert "    Traceback (most recent call last):" in checked.stdout, checked.stdout

    with pytest.raises(FMUError) as info:
        cosim_api.simulate(str(helpless), progress=False)
    assert REASON in str(info.value) and "Traceback" not in str(info.value)
    assert "Traceback (most recent call last):" in info.value.logged and info.value.logged in info.value.__notes__[0]
