"""The plant's integrator against conservation laws, its design order and scipy."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fmu_src import arm
from fmu_src.actuator import clip_torque
from fmu_src.plant import Plant, PlantParams, disturbance

FREE = PlantParams(disturbance=False, payload_mass=0.0)


def run(plant, x, t0, h, n, tau):
    for k in range(n):
        x = plant.step(x, t0 + k * h, h, tau)
    return x


def test_energy_is_conserved_without_torque_or_disturbance():
    plant = Plant(FREE)
    c = plant.coefficients(0.0)
    x = (0.5, 1.5, 1.0, -2.0)
    e0 = arm.total_energy(c, x[:2], x[2:])
    energies = []
    for k in range(5000):
        x = plant.step(x, k * 1e-3, 1e-3, (0.0, 0.0))
        energies.append(arm.total_energy(c, x[:2], x[2:]))
    assert abs(e0) > 1.0
    assert max(abs(e - e0) for e in energies) < 1e-9 * abs(e0)


def test_energy_balance_with_torque_and_disturbance():
    """E(T) - E(0) equals the work of the applied torque, integrated independently by scipy."""
    p = PlantParams(payload_mass=0.0)
    plant = Plant(p)
    c = plant.coefficients(0.0)
    tau = (30.0, 10.0)

    def augmented(t, y):
        dx = plant.derivative(t, tuple(y[:4]), tau)
        d = disturbance(t)
        return [*dx, y[2] * (tau[0] + d[0]) + y[3] * (tau[1] + d[1])]

    sol = solve_ivp(augmented, (0.0, 1.0), [*p.initial_state, 0.0], method="DOP853", rtol=1e-11, atol=1e-12)
    work = sol.y[4, -1]
    x = run(plant, p.initial_state, 0.0, 1e-3, 1000, tau)
    gained = arm.total_energy(c, x[:2], x[2:]) - arm.total_energy(c, p.initial_state[:2], p.initial_state[2:])
    assert abs(work) > 1.0
    assert gained == pytest.approx(work, rel=1e-8)


def scipy_truth(params, tau, x0, t_end):
    plant = Plant(params)
    sol = solve_ivp(lambda t, y: plant.derivative(t, tuple(y), tau), (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-13)
    return sol.y[:, -1]


def test_rk4_converges_with_order_four():
    # Disturbance off: at these coarse steps RK4 would sample the 100 Hz term only at its zeros.
    params = PlantParams(payload_mass=0.0, disturbance=False, substeps=1)
    tau = (25.0, 5.0)
    x0 = (0.5, 1.5, 0.0, 0.0)
    truth = scipy_truth(params, tau, x0, 1.0)
    errors = []
    for n in (25, 50, 100):
        x = run(Plant(params), x0, 0.0, 1.0 / n, n, tau)
        errors.append(np.abs(np.array(x) - truth).max())
    orders = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert orders == pytest.approx([4.0, 4.0], abs=0.25), (errors, orders)


def test_step_straddling_the_payload_time_lands_on_it():
    """A step across t_p is split there: compare with scipy integrating two pieces."""
    params = PlantParams(payload_time=0.0123, disturbance=False, substeps=64)
    tau = (20.0, 5.0)
    plant = Plant(params)
    x0 = params.initial_state
    x = plant.step(x0, 0.0, 0.05, tau)
    free = Plant(PlantParams(payload_mass=0.0, disturbance=False))
    loaded = Plant(PlantParams(payload_time=-1.0, disturbance=False))
    kw = dict(method="DOP853", rtol=1e-12, atol=1e-13)
    a = solve_ivp(lambda t, y: free.derivative(t, tuple(y), tau), (0.0, 0.0123), x0, **kw).y[:, -1]
    b = solve_ivp(lambda t, y: loaded.derivative(t, tuple(y), tau), (0.0123, 0.05), a, **kw).y[:, -1]
    np.testing.assert_allclose(x, b, atol=1e-12)
    smeared = free.step(x0, 0.0, 0.05, tau)
    assert np.abs(np.array(smeared) - b).max() > 1e-6


def test_saturation_clips_each_joint():
    assert clip_torque((200.0, -151.0), 150.0) == (150.0, -150.0)
    assert clip_torque((10.0, -20.0), 150.0) == (10.0, -20.0)
    p = Plant(PlantParams(disturbance=False))
    np.testing.assert_array_equal(p.derivative(0.0, (0.5, 1.5, 0, 0), (1e6, -1e6)), p.derivative(0.0, (0.5, 1.5, 0, 0), (150.0, -150.0)))


def test_disturbance_has_the_paper_form():
    t = 0.3
    fast = 0.5 * math.sin(200 * math.pi * t)
    assert disturbance(t) == pytest.approx((2 * math.sin(t) + fast, math.cos(2 * t) + fast))
    assert disturbance(t, 0.0) == (0.0, 0.0)


def test_the_plant_applies_the_disturbance_of_its_phase():
    """With disturbance_phase p the plant's motion is that of phase 0 under the torque plus the
    difference of the two disturbances: the phase reaches the equations of motion."""
    t, x, tau = 0.0123, (0.4, 1.2, 0.3, -0.2), (10.0, -5.0)
    shifted = Plant(PlantParams(disturbance_phase=1.1))
    extra = tuple(a - b for a, b in zip(disturbance(t, 1.0, 1.1), disturbance(t)))
    plain = Plant(PlantParams(tau_max=1e9))
    expected = plain.derivative(t, x, (tau[0] + extra[0], tau[1] + extra[1]))
    np.testing.assert_allclose(shifted.derivative(t, x, tau), expected, rtol=1e-12, atol=1e-12)
    assert shifted.derivative(t, x, tau) != Plant(PlantParams()).derivative(t, x, tau)


def test_the_disturbance_phase_shifts_only_its_100_hz_component():
    t, phase = 0.3, 0.7
    fast = 0.5 * math.sin(200 * math.pi * t + phase)
    assert disturbance(t, 1.0, phase) == pytest.approx((2 * math.sin(t) + fast, math.cos(2 * t) + fast))
    assert disturbance(t, 1.0, 0.0) == disturbance(t)
    quarter = 1 / 400  # a quarter period of 100 Hz: the phase pi/2 is that much earlier
    assert disturbance(0.01, 1.0, math.pi / 2)[0] - 2 * math.sin(0.01) == pytest.approx(
        disturbance(0.01 + quarter)[0] - 2 * math.sin(0.01 + quarter), abs=1e-12)


@pytest.mark.parametrize(
    "kwargs, culprit",
    [({"substeps": 0}, "substeps"), ({"tau_max": -5.0}, "tau_max"), ({"payload_mass": -1.0}, "payload_mass"), ({"q0": (0.0, float("inf"))}, r"q0\[2\]")],
)
def test_invalid_plant_parameters_are_named(kwargs, culprit):
    with pytest.raises(ValueError, match=culprit):
        Plant(PlantParams(**kwargs))


def test_the_integrator_ends_each_step_exactly_at_its_end_time():
    """The last sub-step ends at t1 itself, not at t0 + span * n / n (which can miss it by a bit)."""
    from fmu_src.integrators import integrate

    t0, t1, n = next((a / 10, b / 10, m) for a in range(1, 30) for b in range(a + 1, 40) for m in (3, 5, 7)
                     if a / 10 + (b / 10 - a / 10) * m / m != b / 10)
    seen = []
    integrate(lambda t, x: (seen.append(t), (1.0,))[1], t0, t1, (0.0,), n)
    assert max(seen) == t1 and min(seen) == t0
