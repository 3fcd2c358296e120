import numpy as np
import pytest

from fmu_src.trajectory import paper_reference


def test_reference_starts_at_rest_at_the_paper_point():
    r = paper_reference(0.0)
    assert r.q == pytest.approx((0.2, 2.0))
    assert r.qdot == pytest.approx((0.0, 0.0), abs=1e-15)


@pytest.mark.parametrize("t", [0.0, 0.1, 0.7, 2.0, 5.0])
def test_derivatives_match_finite_differences(t):
    h = 1e-5
    lo, hi = paper_reference(t - h), paper_reference(t + h)
    np.testing.assert_allclose(paper_reference(t).qdot, (np.array(hi.q) - lo.q) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(paper_reference(t).qddot, (np.array(hi.qdot) - lo.qdot) / (2 * h), atol=1e-8)


def test_reference_settles_at_1_25():
    assert paper_reference(30.0).q == pytest.approx((1.25, 1.25), abs=1e-12)
