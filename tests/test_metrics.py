"""IAE, ITAE and the torque's total variation per second on signals whose figures are known by hand
(the trapezoidal rule is exact on piecewise-linear signals), with the windows' edges."""
import numpy as np
import pytest

from cosim.paper.metrics import iae, itae, joint_figures, total_variation_rate

T = np.arange(0.0, 3.0001, 0.5)  # 0, 0.5, ..., 3.0


def test_iae_integrates_the_absolute_error_up_to_the_horizon_included():
    e = np.where(T < 1.6, -2.0, 0.0)  # -2 until 1.5, then 0
    assert iae(T, e, 1.0) == 2.0  # samples 0, 0.5, 1.0: the one at the horizon counts
    assert iae(T, e, 1.5) == 3.0
    assert iae(T, e, 2.0) == 3.0 + 0.5  # the ramp from 2 at 1.5 down to 0 at 2.0
    assert iae(list(T), list(e), 1.0) == 2.0  # plain lists too


def test_itae_weights_by_time():
    e = np.full(T.shape, 2.0)
    assert itae(T, e, 1.0) == 1.0  # 2 * integral_0^1 t dt
    assert itae(T, -e, 2.0) == 4.0
    assert itae(T + 1.0, e, 2.0) == 3.0  # from the first sample: 2 * integral_1^2 t dt


def test_a_horizon_a_rounding_error_away_from_a_sample_keeps_it():
    t = np.array([0.0, 0.1, 0.2, 0.1 + 0.2])  # the last is 0.30000000000000004
    assert iae(t, np.ones(4), 0.3) == pytest.approx(0.30000000000000004, abs=0)
    late = np.array([0.0, 0.1, 0.2, 0.3 + 1.5e-9])  # 1.5e-9 past: a real sample, not rounding
    assert iae(late, np.ones(4), 0.3) == pytest.approx(0.2, abs=1e-15)
    long = np.array([0.0, 5.0, 10.0 + 5e-9])  # the tolerance grows with the time: 1e-9 relative
    assert iae(long, np.ones(3), 10.0) == pytest.approx(10.0 + 5e-9, abs=1e-15)


def test_too_few_samples_in_the_window_is_an_error_naming_it():
    with pytest.raises(ValueError, match=r"need at least two samples in \[-inf, 0.2\] s, got 1"):
        iae(T, np.ones(T.shape), 0.2)


def test_total_variation_per_second_counts_from_t_from_on():
    tau = np.array([100.0, 0.0, 1.0, 0.0, 1.0, 0.0, 5.0])  # at 0, 0.5, ..., 3.0
    assert total_variation_rate(T, tau, 0.5) == (1 + 1 + 1 + 1 + 5) / 2.5  # from 0.5: the 100 at 0 is out
    assert total_variation_rate(T, tau) == (1 + 1 + 1 + 1 + 5) / 2.5  # 0.5 s is the default
    assert total_variation_rate(T, tau, 1.0) == (1 + 1 + 1 + 5) / 2.0
    assert total_variation_rate(T[:-1], tau[:-1], 1.0) == 3 / 1.5


def test_joint_figures_per_joint_and_no_tv_without_a_steady_part():
    error = np.column_stack([np.full(T.shape, 1.0), np.full(T.shape, -3.0)])
    tau = np.column_stack([np.zeros(T.shape), [0.0, 8.0, 0.0, 1.0, 0.0, 1.0, 0.0]])
    figures = joint_figures(T, error, tau, horizon=2.0)
    assert figures == {"joint1": {"IAE": 2.0, "ITAE": 2.0, "TV": 0.0},
                       "joint2": {"IAE": 6.0, "ITAE": 6.0, "TV": (8 + 1 + 1 + 1 + 1) / 2.5}}
    assert joint_figures(T, error, tau, horizon=2.0, tv_from=1.0)["joint2"]["TV"] == 4 / 2.0
    short = joint_figures(T[:2], error[:2], tau[:2], horizon=0.5)  # ends at 0.5: no steady part
    assert short["joint1"]["TV"] is None and short["joint2"]["IAE"] == 1.5
    assert joint_figures(T[:3], error[:3], tau[:3], horizon=0.5)["joint2"]["TV"] == 16.0  # ends at 1.0 > 0.5


@pytest.mark.parametrize("blocks", [[10001], [1024] * 9 + [785], [1, 2, 3, 5000, 4995]])
@pytest.mark.parametrize("horizon, stop", [(2.0, 10.0), (10.0, 10.0), (0.3, 0.4)])
def test_running_figures_in_any_blocks_equal_the_whole_array_figures(blocks, horizon, stop):
    from cosim.paper.running import RunningFigures

    rng = np.random.default_rng(7)
    n = round(stop / 1e-3) + 1
    time = np.arange(n) * 1e-3
    error, tau = rng.normal(size=(n, 2)), rng.normal(size=(n, 2)) * 50
    expected = joint_figures(time, error, tau, horizon)
    running, i = RunningFigures(horizon), 0
    for size in blocks:
        running.add(time[i:i + size].tolist(), error[i:i + size].tolist(), tau[i:i + size].tolist())
        i += size
    running.add(time[i:].tolist(), error[i:].tolist(), tau[i:].tolist())
    got = running.figures()
    for joint, figures in expected.items():
        for key, value in figures.items():
            assert (got[joint][key] is None) == (value is None)
            if value is not None:
                assert got[joint][key] == pytest.approx(value, rel=1e-12), (joint, key)


def test_running_figures_need_two_samples_in_the_window():
    from cosim.paper.running import RunningFigures

    running = RunningFigures(0.1)
    running.add([0.0], [(1.0, 1.0)], [(0.0, 0.0)])
    with pytest.raises(ValueError, match="need at least two samples"):
        running.figures()


def test_running_figures_with_exactly_two_samples_in_the_window_and_the_tail():
    from cosim.paper.running import RunningFigures

    running = RunningFigures(0.1, tv_from=0.5)
    running.add([0.0, 0.1], [(1.0, 2.0), (3.0, 4.0)], [(0.0, 0.0), (1.0, 1.0)])
    running.add([0.5, 0.6], [(0.0, 0.0), (0.0, 0.0)], [(2.0, 2.0), (5.0, 1.0)])
    got = running.figures()
    expected = joint_figures([0.0, 0.1, 0.5, 0.6], [(1.0, 2.0), (3.0, 4.0), (0.0, 0.0), (0.0, 0.0)],
                             [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (5.0, 1.0)], 0.1)
    for joint in expected:
        assert got[joint] == pytest.approx(expected[joint], rel=1e-12)
    assert got["joint1"]["TV"] == pytest.approx(3.0 / 0.1)
