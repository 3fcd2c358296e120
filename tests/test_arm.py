"""Physics of the two-link arm, checked against properties that hold for any rigid arm."""
import math

import numpy as np
import pytest

from fmu_src import arm
from fmu_src.arm import NOMINAL, ArmParams, Coefficients

PARAM_SETS = {"true": ArmParams(), "nominal": NOMINAL, "with payload": ArmParams().with_payload(2.0)}
GRID = np.linspace(-math.pi, math.pi, 13)
rng = np.random.default_rng(7)


@pytest.fixture(params=list(PARAM_SETS), ids=list(PARAM_SETS))
def coeffs(request):
    return Coefficients.of(PARAM_SETS[request.param])


def test_coefficients_follow_table1():
    c = Coefficients.of(ArmParams())
    # m1 = 0.5, m2 = 1.5, l1 = 1, l2 = 0.8, J = 5, g = 9.81, written out by hand
    assert c.f1 == pytest.approx(2.0 * 1.0 + 1.5 * 0.64 + 5.0)
    assert c.f2 == pytest.approx(1.5 * 0.8)
    assert c.f3 == pytest.approx(0.96)
    assert c.f4 == pytest.approx(5.96)
    assert c.f5 == pytest.approx(2.0 * 9.81)
    assert c.f6 == pytest.approx(1.5 * 0.8 * 9.81)


def test_mass_matrix_is_symmetric_positive_definite(coeffs):
    for q1 in GRID:
        for q2 in GRID:
            m = np.array(arm.mass_matrix(coeffs, (q1, q2)))
            assert m[0, 1] == m[1, 0]
            assert np.linalg.eigvalsh(m).min() > 0.0


def test_mdot_minus_2c_is_skew_symmetric(coeffs):
    h = 1e-6
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, 2)
        qdot = rng.uniform(-3.0, 3.0, 2)
        m_dot = (np.array(arm.mass_matrix(coeffs, q + h * qdot)) - np.array(arm.mass_matrix(coeffs, q - h * qdot))) / (2 * h)
        n = m_dot - 2.0 * np.array(arm.coriolis_matrix(coeffs, q, qdot))
        np.testing.assert_allclose(n + n.T, 0.0, atol=1e-7)


def test_gravity_is_the_gradient_of_the_potential(coeffs):
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(-math.pi, math.pi, 2)
        grad = [
            (arm.potential_energy(coeffs, q + h * d) - arm.potential_energy(coeffs, q - h * d)) / (2 * h)
            for d in np.eye(2)
        ]
        np.testing.assert_allclose(arm.gravity(coeffs, q), grad, atol=1e-7)


def test_coriolis_torque_is_the_matrix_times_qdot(coeffs):
    q, qdot = rng.uniform(-2, 2, 2), rng.uniform(-2, 2, 2)
    np.testing.assert_allclose(arm.coriolis_torque(coeffs, q, qdot), np.array(arm.coriolis_matrix(coeffs, q, qdot)) @ qdot)


def test_forward_dynamics_inverts_inverse_dynamics(coeffs):
    for _ in range(50):
        q, qdot, tau = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2), rng.uniform(-100, 100, 2)
        qdd = arm.forward_dynamics(coeffs, tuple(q), tuple(qdot), tuple(tau))
        m = np.array(arm.mass_matrix(coeffs, q))
        rhs = tau - np.array(arm.coriolis_torque(coeffs, q, qdot)) - np.array(arm.gravity(coeffs, q))
        np.testing.assert_allclose(qdd, np.linalg.solve(m, rhs), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(arm.inverse_dynamics(coeffs, tuple(q), tuple(qdot), qdd), tau, rtol=1e-10, atol=1e-10)


def test_invalid_arm_parameters_are_named():
    with pytest.raises(ValueError, match=r"m1 = -1.0 .*> 0"):
        ArmParams(m1=-1.0).validate()
    with pytest.raises(ValueError, match=r"l2 = 0.0"):
        ArmParams(l2=0.0).validate()
    with pytest.raises(ValueError, match=r"J1 = nan .*finite"):
        ArmParams(J1=float("nan")).validate()
