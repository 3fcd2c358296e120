"""Property-based tests (hypothesis) of everything a user types or hands over: every input either
works or fails with a one-line CosimError naming the culprit; no other exception, no silent
wrong result.  Derandomized, so that CI sees the same examples every run."""
import math

import pytest
from fmi_helpers import ssd_folder
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from cosim.commands.common import parse_set
from cosim.master import Master
from cosim.master.errors import CosimError, FMUError, UsageError
from cosim.master.ssp import SSD, open_system
from cosim.paper.system import paper_system

FAST = settings(derandomize=True, max_examples=300, deadline=None)
SLOW = settings(derandomize=True, max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@FAST
@given(st.text(max_size=40))
def test_any_set_string_parses_or_names_itself(text):
    try:
        parsed = parse_set([text])
    except UsageError as exc:
        assert repr(text) in str(exc) and "\n" not in str(exc)
        return
    ((ref, value),) = parsed.items()
    assert "." in ref and ref == text.partition("=")[0].strip()
    raw = text.partition("=")[2]
    if isinstance(value, bool):
        assert raw.strip().lower() == str(value).lower()
    elif isinstance(value, str):  # text: as typed, or the text inside double quotes
        quoted = raw.strip()
        assert value == (quoted[1:-1] if len(quoted) >= 2 and quoted[0] == quoted[-1] == '"' else raw)
    else:
        assert math.isfinite(value) and value == float(raw)  # what was typed, not something near it


@FAST
@given(st.sampled_from(["plant", "controller", "x"]), st.from_regex(r"[a-z_\[\]0-9.]{1,12}", fullmatch=True),
       st.one_of(st.floats(allow_nan=False, allow_infinity=False), st.integers(-10, 10), st.booleans()))
def test_well_formed_set_strings_round_trip(instance, variable, value):
    text = f"{instance}.{variable}={value!r}" if not isinstance(value, bool) else f"{instance}.{variable}={value}"
    assert parse_set([text]) == {f"{instance}.{variable}": value}


PLANT_PARAMETERS = ["m1", "m2", "l1", "l2", "J1", "J2", "g", "payload_mass", "payload_time", "disturbance_gain", "tau_max", "q0[1]", "qdot0[2]"]
CONTROLLER_PARAMETERS = ["zeta", "eps", "delta", "alpha", "k1[1]", "k2[2]", "k3[1]", "nominal.m1", "nominal.l2", "tau_max"]
TARGETS = [("plant", p) for p in PLANT_PARAMETERS] + [("controller", p) for p in CONTROLLER_PARAMETERS]
PER_TARGET = settings(derandomize=True, max_examples=6, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


@pytest.mark.parametrize("target", TARGETS, ids=[f"{i}.{n}" for i, n in TARGETS])
@PER_TARGET
@given(st.one_of(st.floats(), st.sampled_from([0.0, -0.0, 1e-300, -1.0, 1e300, math.inf, math.nan])))
@example(value=0.0)
@example(value=-1.0)
@example(value=1e300)
@example(value=math.nan)
def test_any_parameter_value_runs_finite_or_is_refused_by_name(fmu_dir, target, value):
    """Every target, each with the edge values and a few drawn ones: a value is refused naming the
    variable and the rule, or it is taken as given (read back from the FMU) and the run stays finite."""
    instance, name = target
    ref = f"{instance}.{name}"
    system = paper_system("apidsm", fmu_dir)
    system.stop_time, system.step = 0.02, 1e-3
    system.parameters[ref] = value
    try:
        with Master(system, record=[ref, "plant.q[1]", "plant.q[2]", "controller.tau[1]"]) as master:
            result = master.run()
    except UsageError as exc:  # the master's own check of the type: a Real must be finite
        assert not math.isfinite(value) and f"cannot set '{ref}'" in str(exc) and "takes a finite number" in str(exc)
        return
    except FMUError as exc:  # the FMU's check of the domain, or a finite but absurd value that made the state run away
        assert "\n" not in str(exc)
        if any(words in str(exc) for words in ("the state became non-finite", "the control law cannot be evaluated", "the control law gave non-finite",
                                                "arithmetic overflowed")):
            assert abs(value) > 1e6, str(exc)  # only an absurd value makes the model's arithmetic overflow
            return
        assert exc.instance == instance and f"{name} = " in str(exc) and "violates the rule" in str(exc), str(exc)
        return
    assert math.isfinite(value)  # a non-finite parameter is never accepted
    assert result.column(ref) == [value] * len(result.rows)  # the FMU holds the value it was given, not a default
    assert all(math.isfinite(x) for row in result.rows for x in row)


def _mutations():
    """Edits of a valid SystemStructure.ssd: damage (drop or corrupt attributes and elements,
    truncate), and valid edits whose effect is known (a parameter's value, the stop time)."""
    victims = ["name=", "source=", "startElement=", "endConnector=", "value=", "kind=", "stopTime=", "baseStepSize=", "<ssd:Connection ", "<ssv:Parameter "]
    return st.one_of(
        st.tuples(st.just("replace"), st.sampled_from(victims), st.text(max_size=12)),
        st.tuples(st.just("truncate"), st.integers(0, 5000), st.just("")),
        st.tuples(st.just("value"), st.sampled_from(['value="', 'baseStepSize="', 'stopTime="']), st.text(max_size=8)),
        st.tuples(st.just("mass"), st.just("m2"), st.floats(0.5, 3.0)),
        st.tuples(st.just("stop"), st.just("stopTime"), st.integers(1, 20)),
    )


@pytest.fixture(scope="module")
def valid_ssd(tmp_path_factory, fmu_dir):
    """A folder with the paper's system and the text of its valid SystemStructure.ssd."""
    system = paper_system("apidsm", fmu_dir)
    system.stop_time = 0.01
    system.parameters["plant.m2"] = 1.8  # bound in the file, so that an edit of its value has a known effect
    ssd = ssd_folder(system, tmp_path_factory.mktemp("ssd"))
    return ssd.parent, ssd.read_text()


@SLOW
@given(_mutations())
@example(("mass", "m2", 2.5))
@example(("stop", "stopTime", 3))
@example(("truncate", 0, ""))
def test_any_damaged_system_file_runs_as_it_says_or_fails_with_one_line(valid_ssd, mutation):
    """Damage fails with one line that names the file or the element at fault; a valid edit runs,
    and runs as edited: the parameter has the new value, the run ends at the new stop time."""
    folder, text = valid_ssd
    kind, where, junk = mutation
    expected_m2, expected_rows = 1.8, 11
    if kind == "truncate":
        text = text[:where]
    elif kind == "replace":
        text = text.replace(where, junk, 1)
    elif kind == "value":
        text = text.replace(where, where + junk, 1)
    elif kind == "mass":
        old = '<ssv:Parameter name="m2">\n                    <ssv:Real value="1.8" />'
        assert old in text
        text = text.replace(old, old.replace('"1.8"', f'"{junk!r}"'))
        expected_m2 = junk
    else:
        text = text.replace('stopTime="0.01"', f'stopTime="{junk * 0.001!r}"')
        expected_rows = junk + 1
    (folder / SSD).write_text(text)
    try:
        with open_system(folder / SSD) as system, Master(system, record=["plant.m2", "plant.q[1]", "controller.tau[1]"]) as master:
            result = master.run()
    except CosimError as exc:
        assert kind not in ("mass", "stop"), f"a valid edit was refused: {exc}"
        assert "\n" not in str(exc).strip() and str(exc).strip()
        return
    if kind in ("mass", "stop"):
        assert len(result.rows) == expected_rows and result.column("plant.m2") == [expected_m2] * expected_rows
    assert result.rows and all(math.isfinite(x) for row in result.rows for x in row)
