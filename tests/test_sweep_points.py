"""The points of a sweep: --vary's two forms and their mistakes, the grid's order, the Latin
hypercube's strata and its seed."""
import numpy as np
import pytest

from cosim.master.errors import UsageError
from cosim.studies.points import Vary, grid, latin_hypercube, parse_vary


@pytest.mark.parametrize("text, expected", [
    ("plant.m2=1.2,1.5,1.8", Vary("plant.m2", values=(1.2, 1.5, 1.8))),
    ("controller.k3[1]=10:20:3", Vary("controller.k3[1]", span=(10.0, 20.0, 3))),
    ("plant.substeps=1,2,4", Vary("plant.substeps", values=(1, 2, 4))),
    ("plant.disturbance=true,false", Vary("plant.disturbance", values=(True, False))),
    ("a.x=5:5:1", Vary("a.x", span=(5.0, 5.0, 1))),
    ("a.x=0:10", Vary("a.x", span=(0.0, 10.0, None))),  # a Latin hypercube's range
    ("a.s=low,high", Vary("a.s", values=("low", "high"))),  # Strings, as --set takes them
    ('a.s="1","a:b"', Vary("a.s", values=("1", "a:b"))),
])
def test_vary_reads_a_list_or_a_range(text, expected):
    assert parse_vary(text) == expected


def test_a_range_includes_both_ends_evenly():
    assert parse_vary("a.x=10:20:3").grid_values() == (10.0, 15.0, 20.0)
    assert parse_vary("a.x=0:1:5").grid_values() == (0.0, 0.25, 0.5, 0.75, 1.0)
    assert parse_vary("a.x=2:3:1").grid_values() == (2.0,)


@pytest.mark.parametrize("text, words", [
    ("plant.m2", "must look like instance.variable=V1,V2,... or instance.variable=START:STOP:N"),
    ("m2=1,2", "must look like instance.variable"),
    ("plant.m2=", "must look like instance.variable"),
    ("plant.m2=1,nan", "'nan' must be finite"),
    ("plant.m2=1:2:3:4", "a range is START:STOP:N (a grid's) or START:STOP (a Latin hypercube's)"),
    ("plant.m2=1:2:0", "N must be a whole number >= 1, got '0'"),
    ("plant.m2=1:2:2.5", "N must be a whole number >= 1, got '2.5'"),
    ("plant.m2=true:2:3", "a range needs numbers at both ends"),
    ("plant.m2=x:2", "a range needs numbers at both ends, got 'x'"),
    ("plant.m2=1.5,1.5", "a value is given twice"),
])
def test_a_bad_vary_is_refused_with_its_rule(text, words):
    with pytest.raises(UsageError) as info:
        parse_vary(text)
    assert f"--vary {text!r}" in str(info.value) and words in str(info.value)


def test_the_grid_is_every_combination_the_first_varying_slowest():
    points = grid([Vary("a.x", values=(1, 2)), Vary("b.y", values=(10, 20, 30))])
    assert points == [{"a.x": 1, "b.y": 10}, {"a.x": 1, "b.y": 20}, {"a.x": 1, "b.y": 30},
                      {"a.x": 2, "b.y": 10}, {"a.x": 2, "b.y": 20}, {"a.x": 2, "b.y": 30}]


def test_a_name_varied_twice_is_refused():
    with pytest.raises(UsageError, match=r"--vary 'a\.x' is given twice"):
        grid([Vary("a.x", values=(1,)), Vary("a.x", values=(2,))])


def test_the_latin_hypercube_hits_each_stratum_once_per_variable_and_follows_its_seed():
    varies = [parse_vary("a.x=0:10"), parse_vary("b.y=-1:1")]
    points = latin_hypercube(varies, 20, seed=4)
    assert points == latin_hypercube(varies, 20, seed=4) and points != latin_hypercube(varies, 20, seed=5)
    x = np.array([p["a.x"] for p in points])
    y = np.array([p["b.y"] for p in points])
    assert sorted(np.floor(x / 10 * 20).astype(int)) == list(range(20))  # one point per twentieth of each range
    assert sorted(np.floor((y + 1) / 2 * 20).astype(int)) == list(range(20))


def test_the_latin_hypercubes_columns_are_drawn_independently():
    """Each parameter from its own column: over many points and three parameters, every pair's
    rank correlation is near 0 (a sample on the diagonal, every parameter in step, would have 1),
    and each column still uses every stratum once.  The bound: for n independent uniform ranks,
    Spearman's rho has a standard deviation of 1/sqrt(n - 1), 0.022 at n = 2000; 0.1 is over four
    of them, for each of three pairs and any seed."""
    from scipy.stats import spearmanr

    n = 2000
    varies = [parse_vary("a.x=0:1"), parse_vary("b.y=10:20"), parse_vary("c.z=-5:5")]
    for seed in (0, 1, 2):
        points = latin_hypercube(varies, n, seed=seed)
        columns = np.array([[p[v.name] for v in varies] for p in points])
        for j, v in enumerate(varies):
            low, high = v.span[:2]
            assert sorted(np.floor((columns[:, j] - low) / (high - low) * n).astype(int)) == list(range(n)), v.name
        rho = spearmanr(columns).statistic
        assert np.all(np.abs(rho[np.triu_indices(3, 1)]) < 0.1), rho


def test_the_latin_hypercube_needs_ranges_without_a_count_and_a_grid_needs_the_count():
    with pytest.raises(UsageError, match=r"--samples draws from ranges: give --vary a.x=START:STOP, not a list"):
        latin_hypercube([parse_vary("a.x=1,2,3")], 5, seed=0)
    with pytest.raises(UsageError, match=r"--vary a.x=0.0:10.0:3: --samples draws its points from a range, START:STOP; a count N belongs to a grid"):
        latin_hypercube([parse_vary("a.x=0:10:3")], 5, seed=0)
    with pytest.raises(UsageError, match=r"--vary a.x=0.0:10.0 is a range for --samples; a grid takes START:STOP:N"):
        grid([parse_vary("a.x=0:10")])
