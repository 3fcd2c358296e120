"""Each control law against the identity its derivation promises on the nominal model.

The sliding variable's derivative is obtained from the surface's definition and the nominal
arm's acceleration under the law's torque (fmu_src.arm.forward_dynamics); the expected value is
the paper's reaching law written out here.
"""
import math

import numpy as np
import pytest

from fmu_src import arm
from fmu_src.anftsm import ANFTSM, ANFTSMParams
from fmu_src.apidsm import APIDSM, APIDSMParams
from fmu_src.arm import NOMINAL, Coefficients
from fmu_src.control import advance
from fmu_src.itsm import ITSM, ITSMParams
from fmu_src.laws import make_law
from fmu_src.trajectory import paper_reference

C0 = Coefficients.of(NOMINAL)
BIG = 1e12  # no actuator limit: the identities hold for the unsaturated torque
rng = np.random.default_rng(2022)


def random_point():
    t = rng.uniform(0.0, 3.0)
    ref = paper_reference(t)
    q = tuple(np.array(ref.q) + rng.uniform(-0.3, 0.3, 2))
    qdot = tuple(np.array(ref.qdot) + rng.uniform(-0.5, 0.5, 2))
    return ref, q, qdot


def nominal_qddot(q, qdot, tau):
    return np.array(arm.forward_dynamics(C0, q, qdot, tau))


@pytest.mark.parametrize("trial", range(20))
def test_apidsm_sdot_equals_the_reaching_law(trial):
    p = APIDSMParams()
    law = APIDSM(p, tau_max=BIG)
    ref, q, qdot = random_point()
    state = (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 10.0 * rng.uniform(), 5.0 * rng.uniform(), rng.uniform())
    out = law.evaluate(state, q, qdot, ref)
    e = np.subtract(q, ref.q)
    ed = np.subtract(qdot, ref.qdot)
    phi = np.abs(e) ** p.alpha * np.arctan(e)
    s = ed + np.multiply(p.k1, e) + np.multiply(p.k2, state[:2])
    np.testing.assert_allclose(out.s, s, rtol=1e-13)
    sdot = nominal_qddot(q, qdot, out.tau_cmd) - ref.qddot + np.multiply(p.k1, ed) + np.multiply(p.k2, phi)
    n_gain = p.eps + (1 + 1 / np.abs(q) - p.eps) * np.exp(-p.delta * np.abs(s))
    reach = np.multiply(p.k3, np.abs(s)) * np.arcsinh(np.divide(p.k2, p.k1) * s) / n_gain
    d_hat = state[2] + state[3] * np.linalg.norm(q) + state[4] * np.dot(qdot, qdot)
    sat = np.where(np.abs(s) < p.zeta, s / p.zeta, np.sign(s))
    np.testing.assert_allclose(sdot, -reach - d_hat * sat, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.rate[:2], phi, rtol=1e-13)


def test_apidsm_adaptation_has_a_dead_zone():
    law = make_law("apidsm")
    ref = paper_reference(1.0)
    on_surface = law.evaluate((0.0, 0.0, 10.0, 5.0, 0.0), ref.q, ref.qdot, ref)
    assert on_surface.s == (0.0, 0.0)
    assert on_surface.rate[2:] == (0.0, 0.0, 0.0)
    q = (ref.q[0] + 0.02, ref.q[1])  # ||s|| = 12 * 0.02 = 0.24 > eps
    off = law.evaluate((0.0, 0.0, 10.0, 5.0, 0.0), q, ref.qdot, ref)
    s_norm = math.hypot(*off.s)
    assert s_norm == pytest.approx(0.24)
    assert off.rate[2:] == pytest.approx((s_norm, s_norm * math.hypot(*q), s_norm * (ref.qdot[0] ** 2 + ref.qdot[1] ** 2)))


@pytest.mark.parametrize("smoothing", [0.0, 0.01])
@pytest.mark.parametrize("trial", range(10))
def test_itsm_equivalent_control_cancels_the_nominal_dynamics(trial, smoothing):
    p = ITSMParams(smoothing=smoothing)
    law = ITSM(p, tau_max=BIG)
    ref, q, qdot = random_point()
    state = tuple(rng.uniform(-0.1, 0.1, 2))
    out = law.evaluate(state, q, qdot, ref)
    e, ed = np.subtract(q, ref.q), np.subtract(qdot, ref.qdot)
    def sig(x, a):
        return np.abs(x) ** a * np.sign(x)

    w = np.multiply(p.K1, sig(e, p.a)) + np.multiply(p.K2, sig(ed, 2 * p.a / (p.a + 1)))
    s = ed + state
    np.testing.assert_allclose(out.s, s, rtol=1e-13)
    # sdot = eddot + w; tau_eq makes it vanish, so what remains is M0^-1 tau_sw
    sdot = nominal_qddot(q, qdot, out.tau_cmd) - ref.qddot + w
    tau_eq = np.array(arm.inverse_dynamics(C0, q, qdot, tuple(np.array(ref.qddot) - w)))
    tau_sw = -(s / (np.linalg.norm(s) + smoothing)) * (p.k0 + p.a0 + p.a2 * np.dot(qdot, qdot) + p.d * np.linalg.norm(tau_eq)) / (1 - p.d)
    np.testing.assert_allclose(sdot, np.linalg.solve(np.array(arm.mass_matrix(C0, q)), tau_sw), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(out.rate, w, rtol=1e-13)


@pytest.mark.parametrize("smoothing", [0.0, 0.01, 1.0])
@pytest.mark.parametrize("trial", range(10))
def test_itsm_bounded_by_its_own_torque_as_printed_solves_its_implicit_equation(trial, smoothing):
    """switching_bound = 1: tau = tau_eq - unit (k0 + a0 + a2 ||qdot||^2 + d ||tau||) / (1 - d), the
    torque on both sides; checked by putting the returned torque into the right side."""
    p = ITSMParams(smoothing=smoothing, switching_bound=1)
    law = ITSM(p, tau_max=BIG)
    ref, q, qdot = random_point()
    state = tuple(rng.uniform(-0.1, 0.1, 2))
    out = law.evaluate(state, q, qdot, ref)
    default = ITSM(ITSMParams(smoothing=smoothing), tau_max=BIG).evaluate(state, q, qdot, ref)
    ed = np.subtract(qdot, ref.qdot)
    w = np.array(default.rate)
    s = ed + state
    tau_eq = np.array(arm.inverse_dynamics(C0, q, qdot, tuple(np.array(ref.qddot) - w)))
    tau = np.array(out.tau_cmd)
    unit = s / (np.linalg.norm(s) + smoothing)
    right = tau_eq - unit * (p.k0 + p.a0 + p.a2 * np.dot(qdot, qdot) + p.d * np.linalg.norm(tau)) / (1 - p.d)
    np.testing.assert_allclose(tau, right, rtol=1e-11, atol=1e-11)
    assert np.linalg.norm(tau - np.array(default.tau_cmd)) > 0 or np.linalg.norm(unit) == 0  # the reading changes the torque


@pytest.mark.parametrize("trial", range(20))
def test_anftsm_sdot_equals_its_reaching_law(trial):
    p = ANFTSMParams()
    law = ANFTSM(p, tau_max=BIG)
    ref, q, qdot = random_point()
    state = tuple(rng.uniform(0.0, 2.0, 3))
    out = law.evaluate(state, q, qdot, ref)
    e, ed = np.subtract(q, ref.q), np.subtract(qdot, ref.qdot)
    s = e + p.k1 * np.abs(e) ** p.a * np.sign(e) + p.k2 * np.abs(ed) ** p.beta * np.sign(ed)
    np.testing.assert_allclose(out.s, s, rtol=1e-13)
    eddot = nominal_qddot(q, qdot, out.tau_cmd) - ref.qddot
    sdot = ed + p.k1 * p.a * np.abs(e) ** (p.a - 1) * ed + p.k2 * p.beta * np.abs(ed) ** (p.beta - 1) * eddot
    d_hat = state[0] + state[1] * np.linalg.norm(q) + state[2] * np.dot(qdot, qdot)
    expected = -p.k2 * p.beta * np.abs(ed) ** (p.beta - 1) * (p.k * s + (d_hat + p.xi) * np.sign(s))
    np.testing.assert_allclose(sdot, expected, rtol=1e-8, atol=1e-9)
    drive = np.linalg.norm(s) * np.linalg.norm(ed) ** (p.beta - 1)
    np.testing.assert_allclose(out.rate, drive * np.array([1.0, np.linalg.norm(q), np.dot(qdot, qdot)]), rtol=1e-12)


@pytest.mark.parametrize("key", ["apidsm", "itsm", "anftsm"])
def test_torque_respects_the_actuator_limit(key):
    law = make_law(key)
    ref = paper_reference(0.0)
    out = law.evaluate(law.initial_state(), (ref.q[0] + 2.0, ref.q[1] - 2.0), (5.0, -5.0), ref)
    assert max(abs(t) for t in out.tau_cmd) > 150.0
    assert all(abs(t) <= 150.0 for t in out.tau)


def test_advance_is_one_euler_step():
    assert advance((1.0, 2.0), (10.0, -10.0), 0.1) == pytest.approx((2.0, 1.0))


@pytest.mark.parametrize(
    "make, culprit",
    [
        (lambda: APIDSM(APIDSMParams(zeta=0.0)), "zeta"),
        (lambda: APIDSM(APIDSMParams(eps=1.5)), "eps"),
        (lambda: APIDSM(APIDSMParams(k1=(12.0, -1.0))), r"k1\[2\]"),
        (lambda: ITSM(ITSMParams(d=1.0)), r"\bd = 1.0"),
        (lambda: ANFTSM(ANFTSMParams(beta=2.5)), "beta"),
        (lambda: APIDSM(APIDSMParams(), tau_max=0.0), "tau_max"),
        (lambda: APIDSM(APIDSMParams(), nominal=NOMINAL.with_payload(-5.0)), "nominal.m2"),
    ],
)
def test_invalid_gains_are_named(make, culprit):
    with pytest.raises(ValueError, match=culprit):
        make()


def test_unknown_law_is_refused():
    with pytest.raises(ValueError, match="unknown controller 'pid'"):
        make_law("pid")


def test_sign_sig_and_the_boundary_layer_at_and_around_zero():
    from fmu_src.control import boundary_layer, sig, sign

    assert [sign(x) for x in (-2.0, -0.0, 0.0, 0.5, 3.0)] == [-1.0, 0.0, 0.0, 1.0, 1.0]
    assert [sig(x, 0.5) for x in (-4.0, 0.0, 9.0)] == [-2.0, 0.0, 3.0]
    assert [boundary_layer(x, 0.2) for x in (-1.0, -0.1, 0.0, 0.1, 0.2, 5.0)] == [-1.0, -0.5, 0.0, 0.5, 1.0, 1.0]


@pytest.mark.parametrize("tau_eq, unit, a, b", [
    ((0.1, 0.2), (0.0, 0.0), 21.0, 0.611),      # s = 0: no switching, so ||tau|| = ||tau_eq||, however small
    ((120.0, -40.0), (0.6, 0.8), 21.0, 0.611),
    ((-3.0, 0.5), (-0.1, 0.05), 0.2, 0.3),
    ((0.0, 0.0), (0.3, -0.2), 1e-3, 0.9),
])
def test_itsm_torque_norm_is_the_fixed_point_of_its_equation(tau_eq, unit, a, b):
    from fmu_src.itsm import torque_norm

    r = 0.0
    for _ in range(500):  # the right side is a contraction (b * ||unit|| < 1): iterate it to the end
        r = math.hypot(tau_eq[0] - unit[0] * (a + b * r), tau_eq[1] - unit[1] * (a + b * r))
    assert torque_norm(tau_eq, unit, a, b) == pytest.approx(r, rel=1e-12, abs=1e-15)
