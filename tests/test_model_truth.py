"""fmu_src against the truths of paper_truth.py (written independently of it): the plant model
against the Lagrangian integrated by DOP853, the three laws against the paper's equations from
states away from the initial ones.  In process, so a mutation tool sees the code (the FMUs run
their own, renamed copy)."""
import numpy as np
import pytest

from fmu_src.laws import make_law
from fmu_src.plant import Plant, PlantParams
from fmu_src.trajectory import Reference
from paper_truth import ANFTSM, APIDSM, H, ITSM, STATES, anftsm, apidsm, commanded, itsm, lagrangian_dynamics, truth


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
