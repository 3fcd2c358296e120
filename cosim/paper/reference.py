"""The monolithic reference run: plant and one control law in a single Python loop, no FMI.

The controller is sampled every ``step`` seconds and its torque held in between (zero-order
hold); the plant integrates over each step with its own RK4 sub-steps.  Time is
t_k = t0 + k * step from the integer k.  This is the truth the co-simulation is held against,
so it is kept as plain as possible.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fmu_src.control import ControlLaw, advance
from fmu_src.plant import Plant, PlantParams
from fmu_src.trajectory import Reference, paper_reference

from ..master.execution import step_count


@dataclass
class Trace:
    """Samples at t_0 .. t_n: plant outputs and the law's output computed from them."""

    law: str
    time: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    tau: np.ndarray
    s: np.ndarray
    e: np.ndarray
    state: np.ndarray
    state_names: tuple[str, ...]


def simulate(
    law: ControlLaw,
    plant_params: PlantParams = PlantParams(),
    stop_time: float = 10.0,
    step: float = 1e-3,
    start_time: float = 0.0,
    reference: Callable[[float], Reference] = paper_reference,
) -> Trace:
    """Run the sampled closed loop from start_time to stop_time."""
    n = step_count(start_time, stop_time, step)
    plant = Plant(plant_params)
    x = plant_params.initial_state
    z = law.initial_state()
    rows_x, rows_out, rows_z, times = [], [], [], []
    for k in range(n + 1):
        t = start_time + k * step
        q, qdot = (x[0], x[1]), (x[2], x[3])
        out = law.evaluate(z, q, qdot, reference(t))
        times.append(t)
        rows_x.append(x)
        rows_out.append(out.tau + out.s + out.e)
        rows_z.append(z)
        if k < n:
            z = advance(z, out.rate, step)
            x = plant.step(x, t, step, out.tau)
    xs = np.array(rows_x)
    outs = np.array(rows_out)
    return Trace(
        law=law.name,
        time=np.array(times),
        q=xs[:, 0:2],
        qdot=xs[:, 2:4],
        tau=outs[:, 0:2],
        s=outs[:, 2:4],
        e=outs[:, 4:6],
        state=np.array(rows_z),
        state_names=law.state_names,
    )
