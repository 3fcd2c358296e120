"""The plan of batched FMI calls (cosim/master/plan.py), on the paper's system."""
from cosim.master import Master
from cosim.paper.system import paper_system


def test_the_paper_loop_costs_six_fmi_calls_per_step(fmus, fmu_dir):
    """Two batched reads, two batched writes (plus the two steps): the recorded outputs ride along
    with the transfer reads because nothing they depend on is set after them."""
    from cosim.master import plan

    with Master(paper_system("apidsm", fmu_dir)) as m:
        kinds = [(type(op).__name__, op.comp.instance, len(op.names)) for op in m._ops]
        assert kinds == [("Get", "plant", 4), ("Set", "controller", 4), ("Get", "controller", 11), ("Set", "plant", 2)]
        assert m._record_slots == list(range(15))
        assert plan.finite([1.0, 2.0]) and not plan.finite([1.0, float("nan")]) and plan.finite([1e308, 1e308])
