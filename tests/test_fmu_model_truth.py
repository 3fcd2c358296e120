"""The FMUs against the truths of paper_truth.py (written independently of fmu_src): model tests
of what users run.  The plant FMU driven through FMPy with held torques against the Lagrangian
integrated by DOP853; each controller FMU's torque, sliding variable, error and state rates
against the paper's equations; the APIDSM dead zone on both sides of eps and at eps exactly."""
import numpy as np
import pytest
from paper_truth import ANFTSM, APIDSM, ITSM, STATES, TRUE_ARM, H, anftsm, apidsm, commanded, itsm, lagrangian_dynamics, paper_matrices, truth


@pytest.fixture(scope="module")
def qdd():
    return lagrangian_dynamics()


def test_the_plant_fmu_follows_the_lagrangian_equations_with_disturbance_payload_and_torque_limit(fmus, qdd, new_instance):
    """Bound 1e-8 rad: DOP853 at rtol 1e-12 and RK4 with 8 sub-steps of 0.125 ms (docs/performance.md: 2e-13 rad
    in the closed loop) are both orders below it; a wrong term (a sign, the payload, the limit, a
    mass) moves q by 1e-4 rad or more over these 2.5 s."""
    steps = 2500  # through the payload pick-up at 2 s
    plant = new_instance(fmus["TwoLinkArm"], "plant").initialize({"substeps": 8})
    rows = [plant.get(["q[1]", "q[2]", "qdot[1]", "qdot[2]"])]
    for k in range(steps):
        plant.set_reals(["tau[1]", "tau[2]"], commanded(k))
        plant.fmu.doStep(k * H, H)
        rows.append(plant.get(["q[1]", "q[2]", "qdot[1]", "qdot[2]"]))
    plant.free()
    gap = np.abs(np.array(rows) - truth(qdd, steps))
    assert gap[:, :2].max() < 1e-8, gap[:, :2].max()
    assert gap[:, 2:].max() < 1e-6, gap[:, 2:].max()


def test_the_lagrangian_has_the_papers_mass_matrix(qdd):
    """The derivation above and EQUATIONS.md's M, C, G are the same arm: checked on a grid."""
    for q1, q2, qd1, qd2 in [(0.3, 1.1, 0.4, -0.7), (-1.0, 2.5, 1.5, 0.2), (2.0, -0.4, -0.3, 0.9)]:
        tau = (7.0, -3.0)
        M, C, G = paper_matrices(TRUE_ARM, (q1, q2), (qd1, qd2))
        expected = np.linalg.solve(M, np.array(tau) - C @ [qd1, qd2] - G)
        assert np.allclose(qdd(q1, q2, qd1, qd2, *tau, TRUE_ARM["m2"]), expected, rtol=1e-12, atol=1e-12)


INPUTS = ("q[1]", "q[2]", "qdot[1]", "qdot[2]", "q_ref[1]", "q_ref[2]", "qdot_ref[1]", "qdot_ref[2]", "qddot_ref[1]", "qddot_ref[2]")


def controller(new_instance, fmus, name, parameters=None):
    return new_instance(fmus[name], name).initialize({"external_reference": True, **(parameters or {})})


def feed(inst, state):
    q, qd, qr, qdr, qddr = state
    inst.set_reals(INPUTS, [*q, *qd, *qr, *qdr, *qddr])
    return np.array(qr), np.array(qdr), np.array(qddr)


@pytest.mark.parametrize("state", STATES)
def test_apidsm_fmu_follows_the_papers_equations_and_adaptation(fmus, state, new_instance):
    inst = controller(new_instance, fmus, "APIDSMController")
    try:
        ref = feed(inst, state)
        integral, a_hat = np.zeros(2), APIDSM["a_hat0"].copy()
        for _ in range(2):  # at the start, then with the integral and the estimates one step on
            tau, s, e, phi, a_rate = apidsm(APIDSM, integral, a_hat, state[0], state[1], ref)
            got = inst.get(["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]"])
            assert np.allclose(got, [*tau, *s, *e], rtol=1e-10, atol=1e-10)
            inst.fmu.doStep(0.0, H)
            integral, a_hat = integral + H * phi, a_hat + H * a_rate
            assert np.allclose(inst.get(["integral[1]", "integral[2]", "a_hat[0]", "a_hat[1]", "a_hat[2]"]), [*integral, *a_hat],
                               rtol=1e-12, atol=1e-14)
    finally:
        inst.free()


@pytest.mark.parametrize("s_norm, adapts", [(0.125, True), (0.15, True), (0.05, False)])
def test_apidsm_adapts_exactly_while_the_sliding_norm_is_at_least_eps(fmus, s_norm, adapts, new_instance):
    """Remark 5: a_hat moves while ||s|| >= eps.  With eps = 0.125 and k1 = 0.5 (exact in binary),
    e = 2 ||s|| on joint 1 at rest gives ||s|| = eps to the bit; 0.15 lies between eps = 0.125 and
    zeta = 0.2, so a law that took the boundary layer for the dead zone would stand still."""
    inst = controller(new_instance, fmus, "APIDSMController", {"eps": 0.125, "k1[1]": 0.5, "k1[2]": 0.5})
    try:
        feed(inst, ((2 * s_norm, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
        assert inst.get(["s[1]", "s[2]"]) == [s_norm, 0.0]
        before = inst.get(["a_hat[0]", "a_hat[1]", "a_hat[2]"])
        inst.fmu.doStep(0.0, H)
        after = inst.get(["a_hat[0]", "a_hat[1]", "a_hat[2]"])
        expected = [b + H * s_norm * f for b, f in zip(before, (1.0, 2 * s_norm, 0.0))] if adapts else before
        assert np.allclose(after, expected, rtol=0, atol=1e-15), (before, after)
    finally:
        inst.free()


# the comparison laws: (FMU, the paper's law, its parameters, the law's state outputs, their start)
COMPARISON = {
    "ITSM": ("ITSMController", itsm, ITSM, ["integral[1]", "integral[2]"], np.zeros(2)),
    "ANFTSM": ("ANFTSMController", anftsm, ANFTSM, ["a_hat[0]", "a_hat[1]", "a_hat[2]"], np.zeros(3)),
}


@pytest.mark.parametrize("state", STATES)
@pytest.mark.parametrize("law", list(COMPARISON))
def test_the_comparison_law_fmus_follow_the_papers_equations(fmus, law, state, new_instance):
    name, paper_law, params, state_outputs, z = COMPARISON[law]
    inst = controller(new_instance, fmus, name)
    try:
        ref = feed(inst, state)
        for _ in range(2):  # at the start, then from the state one step on
            tau, s, e, rate = paper_law(params, z, state[0], state[1], ref)
            assert np.allclose(inst.get(["tau[1]", "tau[2]", "s[1]", "s[2]", "e[1]", "e[2]"]), [*tau, *s, *e], rtol=1e-10, atol=1e-10)
            inst.fmu.doStep(0.0, H)
            z = z + H * rate
            assert np.allclose(inst.get(state_outputs), z, rtol=1e-12, atol=1e-14)
    finally:
        inst.free()
