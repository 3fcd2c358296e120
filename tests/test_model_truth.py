"""fmu_src against the truths of paper_truth.py (written independently of it): the plant model
against the Lagrangian integrated by DOP853, the three laws against the paper's equations from
states away from the initial ones.  In process, so a mutation tool sees the code (the FMUs run
their own, renamed copy)."""
import dataclasses

import numpy as np
import pytest
from paper_truth import (
    ANFTSM,
    APIDSM,
    ITSM,
    STATES,
    TAU_MAX,
    TRUE_ARM,
    H,
    anftsm,
    apidsm,
    commanded,
    disturbance,
    itsm,
    lagrangian_dynamics,
    paper_matrices,
    truth,
)
from scipy.integrate import solve_ivp

from cosim.paper.reference import simulate
from fmu_src.anftsm import ANFTSMParams
from fmu_src.apidsm import APIDSMParams
from fmu_src.arm import ArmParams, Coefficients, forward_dynamics, inverse_dynamics
from fmu_src.itsm import ITSMParams
from fmu_src.laws import LAWS, make_law
from fmu_src.plant import Plant, PlantParams
from fmu_src.trajectory import Reference, paper_reference


@pytest.fixture(scope="module")
def qdd():
    return lagrangian_dynamics()


def test_the_plant_model_follows_the_lagrangian_equations(qdd):
    """fmu_src.plant.Plant with 8 sub-steps against the same truth as the FMU (same bound)."""
    plant, x = Plant(PlantParams(substeps=8)), PlantParams().initial_state
    rows = [x]
    for k in range(2500):
        x = plant.step(x, k * H, H, commanded(k))
        rows.append(x)
    gap = np.abs(np.array(rows) - truth(qdd, 2500))
    assert gap[:, :2].max() < 1e-8 and gap[:, 2:].max() < 1e-6, gap.max(axis=0)


LAW_STATES = [  # law states away from the initial ones: integrals and estimates already moved
    {"apidsm": (0.0, 0.0, 10.0, 5.0, 0.0), "itsm": (0.0, 0.0), "anftsm": (0.0, 0.0, 0.0)},
    {"apidsm": (0.004, -0.02, 10.3, 5.6, 0.2), "itsm": (0.05, -0.08), "anftsm": (0.4, 0.1, 0.02)},
]


@pytest.mark.parametrize("z", LAW_STATES)
@pytest.mark.parametrize("state", STATES)
def test_the_three_laws_follow_the_papers_equations(state, z):
    q, qd, qr, qdr, qddr = state
    ref = (np.array(qr), np.array(qdr), np.array(qddr))
    reference = Reference(q=qr, qdot=qdr, qddot=qddr)
    for key in ("apidsm", "itsm", "anftsm"):
        out = make_law(key).evaluate(z[key], q, qd, reference)
        if key == "apidsm":
            tau, s, e, phi, a_rate = apidsm(APIDSM, np.array(z[key][:2]), np.array(z[key][2:]), q, qd, ref)
            rate = [*phi, *a_rate]
        elif key == "itsm":
            tau, s, e, rate = itsm(ITSM, np.array(z[key]), q, qd, ref)
        else:
            tau, s, e, rate = anftsm(ANFTSM, np.array(z[key]), q, qd, ref)
        assert np.allclose(out.tau, tau, rtol=1e-10, atol=1e-10), key
        assert np.allclose([*out.s, *out.e], [*s, *e], rtol=1e-12, atol=1e-14), key
        assert np.allclose(out.rate, rate, rtol=1e-10, atol=1e-14), key


OTHER_ARM = dict(m1=0.7, m2=1.1, l1=1.3, l2=0.6, J1=2.0, J2=3.5, g=9.7)  # no length of 1: every power shows


def test_the_arm_model_of_any_geometry_follows_the_lagrangian():
    """Forward and inverse dynamics of fmu_src.arm against the Lagrangian of an arm unlike the
    paper's (a length of 1 m would hide l1 against l1**2)."""
    qdd = lagrangian_dynamics(OTHER_ARM)
    c = Coefficients.of(ArmParams(**OTHER_ARM))
    for q, qd, tau in [((0.3, 1.1), (0.4, -0.7), (7.0, -3.0)), ((-1.0, 2.5), (1.5, 0.2), (-2.0, 4.0))]:
        expected = qdd(*q, *qd, *tau, OTHER_ARM["m2"])
        assert np.allclose(forward_dynamics(c, q, qd, tau), expected, rtol=1e-12, atol=1e-12)
        assert np.allclose(inverse_dynamics(c, q, qd, tuple(expected)), tau, rtol=1e-12, atol=1e-12)


def test_the_plant_with_a_scaled_disturbance_and_the_payload_on_from_its_time(qdd):
    plant = Plant(PlantParams(disturbance_gain=0.5, substeps=8))
    x, tau = (0.4, 1.2, 0.3, -0.2), (10.0, 4.0)
    for t, m2 in ((1.0, TRUE_ARM["m2"]), (2.0, TRUE_ARM["m2"] + 2.0)):  # at payload_time the payload is on
        d = disturbance(t)
        a = qdd(*x, tau[0] + 0.5 * d[0], tau[1] + 0.5 * d[1], m2)
        assert np.allclose(plant.derivative(t, x, tau), (x[2], x[3], *a), rtol=1e-12, atol=1e-12), t


GAINS = {  # every gain away from the paper's (and away from 1), per law
    "apidsm": dict(k1=(3.0, 7.0), k2=(11.0, 4.0), alpha=3.0, k3=(6.0, 2.5), eps=0.3, delta=5.0, zeta=0.7, a_hat0=(2.0, 1.5, 0.5)),
    "itsm": dict(a=0.7, K1=(4.0, 3.0), K2=(2.0, 5.0), k0=2.0, a0=3.0, a2=1.5, d=0.2, smoothing=0.05),
    "anftsm": dict(a=3.0, beta=1.4, k1=2.5, k2=0.5, k=20.0, xi=1.5, lam=(0.5, 2.0, 3.0), a_hat0=(0.1, 0.2, 0.3)),
}
PARAMS = {"apidsm": APIDSMParams, "itsm": ITSMParams, "anftsm": ANFTSMParams}


def paper_gains(key):
    g = {k: np.array(v) if isinstance(v, tuple) else v for k, v in GAINS[key].items()}
    return {"apidsm": dict(APIDSM, **g), "itsm": dict(ITSM, **g), "anftsm": dict(ANFTSM, **g)}[key]


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("key", ["apidsm", "itsm", "anftsm"])
def test_the_laws_follow_the_papers_equations_with_other_gains(key, state):
    law = LAWS[key].load()[0](PARAMS[key](**GAINS[key]))
    z = {"apidsm": (0.01, -0.03, 2.5, 1.0, 0.2), "itsm": (0.02, 0.05), "anftsm": (0.3, 0.2, 0.1)}[key]
    q, qd, qr, qdr, qddr = state
    ref = (np.array(qr), np.array(qdr), np.array(qddr))
    out = law.evaluate(z, q, qd, Reference(q=qr, qdot=qdr, qddot=qddr))
    p = paper_gains(key)
    if key == "apidsm":
        tau, s, e, phi, a_rate = apidsm(p, np.array(z[:2]), np.array(z[2:]), q, qd, ref)
        rate = [*phi, *a_rate]
    elif key == "itsm":
        tau, s, e, rate = itsm(p, np.array(z), q, qd, ref)
    else:
        tau, s, e, rate = anftsm(p, np.array(z), q, qd, ref)
    assert np.allclose(out.tau, tau, rtol=1e-10, atol=1e-10)
    assert np.allclose([*out.s, *out.e], [*s, *e], rtol=1e-12, atol=1e-14)
    assert np.allclose(out.rate, rate, rtol=1e-10, atol=1e-14)
    a_hat0 = GAINS[key].get("a_hat0")
    assert law.initial_state() == {"apidsm": (0.0, 0.0, *(a_hat0 or ())), "itsm": (0.0, 0.0), "anftsm": a_hat0}[key]


@pytest.mark.parametrize("s_norm, adapts", [(0.125, True), (0.15, True), (0.05, False)])
def test_the_apidsm_law_adapts_exactly_while_the_sliding_norm_is_at_least_eps(s_norm, adapts):
    law = make_law("apidsm")
    law = type(law)(dataclasses.replace(law.params, eps=0.125, k1=(0.5, 0.5)))
    out = law.evaluate(law.initial_state(), (2 * s_norm, 0.0), (0.0, 0.0), Reference(q=(0.0, 0.0), qdot=(0.0, 0.0), qddot=(0.0, 0.0)))
    assert out.s == (s_norm, 0.0)
    assert out.rate[2:] == ((s_norm, s_norm * 2 * s_norm, 0.0) if adapts else (0.0, 0.0, 0.0))


def test_itsm_as_printed_has_no_switching_term_on_the_surface():
    """smoothing = 0 and s = 0 exactly: s/||s|| is taken as 0, the torque is the equivalent one."""
    law = LAWS["itsm"].load()[0](dataclasses.replace(ITSMParams(), smoothing=0.0))
    ref = Reference(q=(0.5, 1.5), qdot=(0.0, 0.0), qddot=(0.2, -0.1))
    out = law.evaluate((0.0, 0.0), (0.5, 1.5), (0.0, 0.0), ref)
    M, _C, G = paper_matrices(dict(TRUE_ARM, m1=0.4, m2=1.2), (0.5, 1.5), (0.0, 0.0))
    assert out.s == (0.0, 0.0)
    assert np.allclose(out.tau, M @ np.array(ref.qddot) + G, rtol=1e-12)


def test_make_law_passes_its_options_and_names_the_choices():
    assert make_law("apidsm", tau_max=10.0).evaluate((0.0, 0.0, 10.0, 5.0, 0.0), (0.0, 0.0), (0.0, 0.0), paper_reference(0.0)).tau == (10.0, 10.0)
    with pytest.raises(ValueError, match=r"^unknown controller 'pid'; choose one of apidsm, itsm, anftsm$"):
        make_law("pid")
    with pytest.raises(ValueError, match=r"^parameter tau_max = 0\.0 violates the rule: must be > 0$"):
        make_law("itsm", tau_max=0.0)


def test_the_monolithic_closed_loop_follows_the_papers_controller_on_the_lagrangian_plant(qdd):
    """cosim.paper.reference.simulate (APIDSM, 0.3 s) against a closed loop written here: the paper's
    APIDSM in numpy, sampled every 1 ms (forward Euler of its states, torque held), and the
    Lagrangian plant with disturbance integrated by DOP853 between samples.  Bound as above."""
    steps = 300
    trace = simulate(make_law("apidsm"), PlantParams(substeps=8), stop_time=steps * H, step=H)
    x, integral, a_hat = np.array([0.5, 1.5, 0.0, 0.0]), np.zeros(2), APIDSM["a_hat0"].copy()
    for k in range(steps + 1):
        t = k * H
        r = paper_reference(t)
        tau, s, e, phi, a_rate = apidsm(APIDSM, integral, a_hat, x[:2], x[2:], (np.array(r.q), np.array(r.qdot), np.array(r.qddot)))
        assert np.allclose(trace.q[k], x[:2], rtol=0, atol=1e-8) and np.allclose(trace.qdot[k], x[2:], rtol=0, atol=1e-6), k
        assert np.allclose(trace.tau[k], tau, rtol=1e-6, atol=1e-6) and np.allclose(trace.s[k], s, atol=1e-6), k
        assert np.allclose(trace.e[k], e, atol=1e-8) and np.allclose(trace.state[k], [*integral, *a_hat], rtol=1e-9, atol=1e-9), k
        if k == steps:
            break

        def f(t, y, tau=tau):
            d = disturbance(t)
            return [y[2], y[3], *qdd(*y, tau[0] + d[0], tau[1] + d[1], TRUE_ARM["m2"])]

        x = solve_ivp(f, (t, t + H), x, method="DOP853", rtol=1e-12, atol=1e-12).y[:, -1]
        integral, a_hat = integral + H * phi, a_hat + H * a_rate
    assert trace.law == "APIDSM" and trace.state_names == make_law("apidsm").state_names
    assert np.all(np.abs(trace.tau) <= TAU_MAX) and trace.time[-1] == steps * H and len(trace.time) == steps + 1
