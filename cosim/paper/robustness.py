"""`cosim robustness`: the APIDSM loop over random draws of the plant's uncertainty.

Each sample co-simulates the paper's system (the FMUs, through our master) with the plant's
true masses scaled by U(0.7, 1.3) each, the disturbance amplitude by U(0, 3), a payload of
U(0, 3) kg picked up at U(0.5, 8) s, and start angles q_ref(0) + U(-1, 1) rad per joint.  Sample i
draws from numpy's SeedSequence(seed, spawn_key=(i,)), so a sample's draws and result depend only
on the seed and its index, not on the number or kind of workers.

A sample passes when the loop stays finite, bounded (|q| <= 10 rad, |qdot| <= 100 rad/s), the
applied torque within the limit, and the tracking error settles: over the last second it moves
by less than 0.01 rad (peak to peak) per joint.  The steady error itself is reported, not
judged: see docs/reliability.md for what it shows.

Samples run where cosim.studies.distribute runs a study's tasks (the one implementation of it):
in parallel processes across the machine's cores, or on a dask.distributed cluster given its
scheduler's address, where the FMUs travel to the workers once, as bytes.
"""
from __future__ import annotations

import numpy as np

from ..master.errors import CosimError, UsageError
from ..studies.distribute import Stop, distribute, materialize

__all__ = ["Stop", "draws", "run_sample", "study", "table", "worst"]

Q_BOUND, QDOT_BOUND, SETTLE_P2P, SETTLE_WINDOW = 10.0, 100.0, 0.01, 1.0


def draws(seed: int, index: int, masses: tuple[float, float], q_ref0: tuple[float, float]) -> dict:
    """The overrides of sample ``index``: instance.variable -> value."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
    m1, m2 = (float(m * rng.uniform(0.7, 1.3)) for m in masses)
    return {
        "plant.m1": m1,
        "plant.m2": m2,
        "plant.disturbance_gain": float(rng.uniform(0.0, 3.0)),
        "plant.payload_mass": float(rng.uniform(0.0, 3.0)),
        "plant.payload_time": float(rng.uniform(0.5, 8.0)),
        "plant.q0[1]": float(q_ref0[0] + rng.uniform(-1.0, 1.0)),
        "plant.q0[2]": float(q_ref0[1] + rng.uniform(-1.0, 1.0)),
    }


def run_sample(task: dict, bundle: dict) -> dict:
    """Co-simulate one sample; never raises: a fault is a failed sample with its reason."""
    from ..master.execution import Master
    from ..master.system import System
    from .system import paper_connections

    paths = materialize(bundle)
    system = System(components={"plant": paths["plant"], "controller": paths["controller"]}, connections=paper_connections(),
                    parameters=dict(task["draws"]), stop_time=task["stop_time"], step=task["step"])
    out = {"index": task["index"], "draws": task["draws"], "q0_offset": task["q0_offset"]}
    record = ["plant.q[1]", "plant.q[2]", "plant.qdot[1]", "plant.qdot[2]", "controller.tau[1]", "controller.tau[2]",
              "controller.e[1]", "controller.e[2]"]
    try:
        with Master(system, record=record) as master:
            tau_max = float(master.components["controller"].variable("tau_max").start)
            rows = np.array(master.run().rows)
    except CosimError as exc:
        return {**out, "passed": False, "reason": str(exc)}
    t, q, qdot, tau, e = rows[:, 0], rows[:, 1:3], rows[:, 3:5], rows[:, 5:7], rows[:, 7:9]
    tail = t >= t[-1] - SETTLE_WINDOW - 1e-9
    out.update({
        "max_abs_q": float(np.abs(q).max()),
        "max_abs_qdot": float(np.abs(qdot).max()),
        "max_abs_tau": float(np.abs(tau).max()),
        "tau_max": tau_max,
        "steady_error": [float(np.abs(e[tail, j]).max()) for j in (0, 1)],
        "settle_p2p": [float(np.ptp(e[tail, j])) for j in (0, 1)],
    })
    reasons = []
    if not np.isfinite(rows).all():
        reasons.append("non-finite values")
    if out["max_abs_q"] > Q_BOUND or out["max_abs_qdot"] > QDOT_BOUND:
        reasons.append(f"unbounded: max |q| {out['max_abs_q']:.3g} rad, max |qdot| {out['max_abs_qdot']:.3g} rad/s")
    if out["max_abs_tau"] > tau_max:
        reasons.append(f"torque {out['max_abs_tau']:.6g} N m above the limit {tau_max:g}")
    if max(out["settle_p2p"]) >= SETTLE_P2P:
        reasons.append(f"not settled: the error moves {max(out['settle_p2p']):.3g} rad over the last {SETTLE_WINDOW:g} s")
    return {**out, "passed": not reasons, "reason": "; ".join(reasons)}


def study(samples: int, seed: int, plant_fmu: str, controller_fmu: str, stop_time: float = 10.0, step: float = 1e-3,
          workers: int | None = None, scheduler: str | None = None, stop: Stop | None = None) -> list[dict]:
    """Every sample's result, in index order; after ``stop.stop()``, the samples finished by then."""
    from fmpy import read_model_description

    from fmu_src.trajectory import paper_reference

    if samples < 1:
        raise UsageError(f"--samples {samples} must be at least 1")
    if stop_time < 8.0 + SETTLE_WINDOW + 1.0:
        raise UsageError(f"--stop-time {stop_time:g} must leave {SETTLE_WINDOW + 1.0:g} s after the latest payload time (8 s)")
    md = {v.name: v.start for v in read_model_description(plant_fmu).modelVariables}
    masses = (float(md["m1"]), float(md["m2"]))
    q_ref0 = paper_reference(0.0).q
    tasks = []
    for i in range(samples):
        d = draws(seed, i, masses, q_ref0)
        offset = [d["plant.q0[1]"] - q_ref0[0], d["plant.q0[2]"] - q_ref0[1]]
        tasks.append({"index": i, "draws": d, "q0_offset": offset, "stop_time": stop_time, "step": step})
    return distribute(run_sample, tasks, {"plant": plant_fmu, "controller": controller_fmu}, workers, scheduler, stop)


def worst(results: list[dict]) -> dict:
    """The failed sample, else the one with the largest steady error."""
    failed = [r for r in results if not r["passed"]]
    if failed:
        return failed[0]
    return max(results, key=lambda r: max(r["steady_error"]))


def table(results: list[dict]) -> str:
    head = (f"{'#':>3} {'m1':>5} {'m2':>5} {'dist':>5} {'payload':>12} {'dq0[1]':>7} {'dq0[2]':>7}"
            f" {'steady |e| [rad]':>19} {'max|tau|':>8}  result")
    lines = [head]
    for r in results:
        d = r["draws"]
        cells = (f"{r['index']:>3} {d['plant.m1']:>5.2f} {d['plant.m2']:>5.2f} {d['plant.disturbance_gain']:>5.2f}"
                 f" {d['plant.payload_mass']:>4.2f} kg@{d['plant.payload_time']:>4.2f}s")
        cells += f" {r['q0_offset'][0]:>+7.3f} {r['q0_offset'][1]:>+7.3f}"
        if "steady_error" in r:
            cells += f" {r['steady_error'][0]:>9.2e} {r['steady_error'][1]:>9.2e} {r['max_abs_tau']:>8.1f}"
        else:
            cells += f" {'-':>19} {'-':>8}"
        lines.append(cells + ("  ok" if r["passed"] else f"  FAILED: {r['reason']}"))
    return "\n".join(lines)
