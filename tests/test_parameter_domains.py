"""Every parameter's domain, from the documented rules (the variable tables of docs/fmus.md, the paper's
ranges): a value outside is refused with a ParameterError naming that parameter as the FMU
calls it, the value and the rule; a value on the edge of a closed domain is accepted.

FMI names: per-joint pairs are name[1], name[2]; the adaptive triples name[0]..name[2]; the
ANFTSM rates are called lambda."""
import dataclasses
import math

import pytest

from fmu_src.anftsm import ANFTSMParams
from fmu_src.apidsm import APIDSMParams
from fmu_src.arm import ArmParams
from fmu_src.checks import ParameterError
from fmu_src.itsm import ITSMParams
from fmu_src.plant import PlantParams

FINITE, POSITIVE, NONNEGATIVE = "must be a finite real number", "must be > 0", "must be >= 0"
# (class, field, FMI name, entry index or None, value outside, rule, value on the edge that passes or None)
RULES = [
    (APIDSMParams, "k1", "k1[2]", 1, 0.0, POSITIVE, None),
    (APIDSMParams, "k2", "k2[1]", 0, -1.0, POSITIVE, None),
    (APIDSMParams, "alpha", "alpha", None, -0.5, NONNEGATIVE, 0.0),
    (APIDSMParams, "k3", "k3[2]", 1, 0.0, POSITIVE, None),
    (APIDSMParams, "eps", "eps", None, 1.0, "must lie in (0, 1)", None),
    (APIDSMParams, "eps", "eps", None, 0.0, "must lie in (0, 1)", None),
    (APIDSMParams, "delta", "delta", None, 0.0, POSITIVE, None),
    (APIDSMParams, "zeta", "zeta", None, 0.0, POSITIVE, None),
    (APIDSMParams, "a_hat0", "a_hat0[2]", 2, -1e-9, NONNEGATIVE, 0.0),
    (APIDSMParams, "y_min", "y_min", None, 0.0, POSITIVE, None),
    (ITSMParams, "a", "a", None, 1.0, "must lie in (0, 1)", None),
    (ITSMParams, "K1", "K1[1]", 0, 0.0, POSITIVE, None),
    (ITSMParams, "K2", "K2[2]", 1, -2.0, POSITIVE, None),
    (ITSMParams, "k0", "k0", None, -1.0, NONNEGATIVE, 0.0),
    (ITSMParams, "a0", "a0", None, -1.0, NONNEGATIVE, 0.0),
    (ITSMParams, "a2", "a2", None, -1.0, NONNEGATIVE, 0.0),
    (ITSMParams, "d", "d", None, 1.0, "must lie in (0, 1)", None),
    (ITSMParams, "smoothing", "smoothing", None, -0.01, NONNEGATIVE, 0.0),
    (ANFTSMParams, "a", "a", None, 0.0, POSITIVE, None),
    (ANFTSMParams, "beta", "beta", None, 2.0, "must lie in (1, 2)", None),
    (ANFTSMParams, "beta", "beta", None, 1.0, "must lie in (1, 2)", None),
    (ANFTSMParams, "k1", "k1", None, -1.0, NONNEGATIVE, 0.0),
    (ANFTSMParams, "k2", "k2", None, 0.0, POSITIVE, None),
    (ANFTSMParams, "k", "k", None, 0.0, POSITIVE, None),
    (ANFTSMParams, "xi", "xi", None, -0.1, NONNEGATIVE, 0.0),
    (ANFTSMParams, "lam", "lambda[1]", 1, -1.0, NONNEGATIVE, 0.0),
    (ANFTSMParams, "a_hat0", "a_hat0[0]", 0, -1.0, NONNEGATIVE, 0.0),
    (ArmParams, "m1", "m1", None, 0.0, POSITIVE, None),
    (ArmParams, "m2", "m2", None, -1.0, POSITIVE, None),
    (ArmParams, "l1", "l1", None, 0.0, POSITIVE, None),
    (ArmParams, "l2", "l2", None, 0.0, POSITIVE, None),
    (ArmParams, "J1", "J1", None, 0.0, POSITIVE, None),
    (ArmParams, "J2", "J2", None, 0.0, POSITIVE, None),
    (ArmParams, "g", "g", None, -9.81, NONNEGATIVE, 0.0),
    (PlantParams, "payload_mass", "payload_mass", None, -2.0, NONNEGATIVE, 0.0),
    (PlantParams, "payload_time", "payload_time", None, math.inf, FINITE, None),
    (PlantParams, "disturbance_gain", "disturbance_gain", None, -1.0, NONNEGATIVE, 0.0),
    (PlantParams, "tau_max", "tau_max", None, 0.0, POSITIVE, None),
    (PlantParams, "substeps", "substeps", None, 0, "must be an integer in [1, 10000]", 1),
    (PlantParams, "substeps", "substeps", None, 10001, "must be an integer in [1, 10000]", 10000),
    (PlantParams, "q0", "q0[2]", 1, math.nan, FINITE, None),
    (PlantParams, "qdot0", "qdot0[1]", 0, math.inf, FINITE, None),
]


def with_value(cls, field, index, value):
    default = getattr(cls(), field)
    if index is not None:
        value = tuple(value if i == index else v for i, v in enumerate(default))
    return dataclasses.replace(cls(), **{field: value})


@pytest.mark.parametrize("cls, field, name, index, bad, rule, edge", RULES, ids=[f"{r[0].__name__}-{r[2]}-{r[4]}" for r in RULES])
def test_a_parameter_outside_its_domain_is_refused_by_name(cls, field, name, index, bad, rule, edge):
    with pytest.raises(ParameterError) as info:
        with_value(cls, field, index, bad).validate()
    assert (info.value.name, info.value.rule) == (name, rule)
    assert str(info.value) == f"parameter {name} = {bad!r} violates the rule: {rule}"
    if edge is not None:
        with_value(cls, field, index, edge).validate()


@pytest.mark.parametrize("cls", [APIDSMParams, ITSMParams, ANFTSMParams, ArmParams, PlantParams])
def test_every_scalar_parameter_refuses_nan_by_its_own_name(cls):
    """NaN is outside every domain: each field, and each entry of a tuple, names itself."""
    base = {"lam": "lambda"}
    for f in dataclasses.fields(cls):
        default = getattr(cls(), f.name)
        if dataclasses.is_dataclass(default) or (isinstance(default, (bool, int)) and not isinstance(default, float)):
            continue
        entries = range(len(default)) if isinstance(default, tuple) else [None]
        for index in entries:
            first = 1 if isinstance(default, tuple) and len(default) == 2 else 0
            name = base.get(f.name, f.name) + ("" if index is None else f"[{index + first}]")
            with pytest.raises(ParameterError) as info:
                with_value(cls, f.name, index, math.nan).validate()
            assert (info.value.name, info.value.rule) == (name, FINITE), (cls.__name__, f.name, index)


@pytest.mark.parametrize("cls, field, length, rule", [
    (APIDSMParams, "a_hat0", 2, "must have three entries"),
    (ANFTSMParams, "lam", 4, "must have three entries"),
    (ANFTSMParams, "a_hat0", 2, "must have three entries"),
    (APIDSMParams, "k1", 3, "must have one value per joint (2)"),
    (ITSMParams, "K2", 1, "must have one value per joint (2)"),
])
def test_a_tuple_of_the_wrong_length_is_refused(cls, field, length, rule):
    with pytest.raises(ParameterError) as info:
        dataclasses.replace(cls(), **{field: (1.0,) * length}).validate()
    assert info.value.rule == rule and info.value.value == (1.0,) * length
    assert info.value.name == {"lam": "lambda"}.get(field, field)


def test_the_plant_names_its_arm_parameters_without_a_prefix_and_the_nominal_model_with_one():
    with pytest.raises(ParameterError, match=r"^parameter m2 = -1\.0 violates"):
        PlantParams(arm=ArmParams(m2=-1.0)).validate()
    with pytest.raises(ParameterError, match=r"^parameter nominal\.J1 = 0\.0 violates"):
        ArmParams(J1=0.0).validate(prefix="nominal.")


def test_a_boolean_is_not_a_real_and_a_float_is_not_a_count():
    from fmu_src.checks import finite, whole_in_range

    def count(name, value):
        whole_in_range(name, value, 1, 10)

    for check, value in ((finite, True), (count, True), (count, 2.0), (count, "3"), (count, 0), (count, 11)):
        with pytest.raises(ParameterError):
            check("x", value)
    finite("x", 3)  # an int is a real
    count("x", 1)
    count("x", 10)
