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

It is a Study (cosim.studies) like any sweep: the draws are its points, the verdict its metric
(Verdict, reading the recorded signals by name), and it runs where a study runs: in parallel
processes across the machine's cores, or on a dask.distributed cluster given its scheduler's
address, where the FMUs travel to the workers once, as bytes.
"""
from __future__ import annotations

import numpy as np

from ..master.errors import UsageError
from ..master.system import System
from ..studies.distribute import Stop
from ..studies.metrics import Metric
from ..studies.study import Study
from .system import paper_connections

__all__ = ["Stop", "Verdict", "draws", "robustness_study", "sample_of", "study", "table", "worst"]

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


RECORD = ("plant.q[1]", "plant.q[2]", "plant.qdot[1]", "plant.qdot[2]", "controller.tau[1]", "controller.tau[2]",
          "controller.e[1]", "controller.e[2]")
FIGURES = ("max_abs_q", "max_abs_qdot", "max_abs_tau", "tau_max", "steady_error[1]", "steady_error[2]", "settle_p2p[1]",
           "settle_p2p[2]", "passed", "reason")


class Verdict(Metric):
    """A sample's figures and whether it passes (the rule above), by name from what it records;
    ``tau_max``: the controller's torque limit."""

    name = "verdict"
    record = RECORD

    def __init__(self, tau_max: float):
        self.tau_max = tau_max

    def columns(self, recorded: list[str]) -> list[str]:
        return list(FIGURES)

    def compute(self, time, signals) -> list:
        q, qdot = (np.column_stack([signals[f"plant.{name}[{j}]"] for j in (1, 2)]) for name in ("q", "qdot"))
        tau = np.column_stack([signals[f"controller.tau[{j}]"] for j in (1, 2)])
        e = np.column_stack([signals[f"controller.e[{j}]"] for j in (1, 2)])
        tail = time >= time[-1] - SETTLE_WINDOW - 1e-9
        figures = {"max_abs_q": float(np.abs(q).max()), "max_abs_qdot": float(np.abs(qdot).max()),
                   "max_abs_tau": float(np.abs(tau).max()), "tau_max": self.tau_max}
        steady = [float(np.abs(e[tail, j]).max()) for j in (0, 1)]
        settle = [float(np.ptp(e[tail, j])) for j in (0, 1)]
        reasons = []
        if not all(np.isfinite(x).all() for x in (time, q, qdot, tau, e)):
            reasons.append("non-finite values")
        if figures["max_abs_q"] > Q_BOUND or figures["max_abs_qdot"] > QDOT_BOUND:
            reasons.append(f"unbounded: max |q| {figures['max_abs_q']:.3g} rad, max |qdot| {figures['max_abs_qdot']:.3g} rad/s")
        if figures["max_abs_tau"] > self.tau_max:
            reasons.append(f"torque {figures['max_abs_tau']:.6g} N m above the limit {self.tau_max:g}")
        if max(settle) >= SETTLE_P2P:
            reasons.append(f"not settled: the error moves {max(settle):.3g} rad over the last {SETTLE_WINDOW:g} s")
        return [*figures.values(), *steady, *settle, not reasons, "; ".join(reasons)]


def sample_of(result: dict, q_ref0: tuple[float, float]) -> dict:
    """A study's row as a sample: its draws, its start-angle offsets, its figures by name, or the
    reason its run failed."""
    d = result["values"]
    out = {"index": result["index"], "draws": d, "q0_offset": [d["plant.q0[1]"] - q_ref0[0], d["plant.q0[2]"] - q_ref0[1]]}
    if result["error"]:
        return {**out, "passed": False, "reason": result["error"]}
    figures = dict(zip(FIGURES, result["results"]))
    out.update({name: figures[name] for name in ("max_abs_q", "max_abs_qdot", "max_abs_tau", "tau_max")})
    out.update({"steady_error": [figures["steady_error[1]"], figures["steady_error[2]"]],
                "settle_p2p": [figures["settle_p2p[1]"], figures["settle_p2p[2]"]]})
    return {**out, "passed": figures["passed"], "reason": figures["reason"]}


def robustness_study(samples: int, seed: int, plant_fmu: str, controller_fmu: str, stop_time: float = 10.0,
                     step: float = 1e-3) -> Study:
    """The study: the paper's loop from the given FMUs, one point per sample (its draws)."""
    from fmpy import read_model_description

    from fmu_src.trajectory import paper_reference

    if samples < 1:
        raise UsageError(f"--samples {samples} must be at least 1")
    if stop_time < 8.0 + SETTLE_WINDOW + 1.0:
        raise UsageError(f"--stop-time {stop_time:g} must leave {SETTLE_WINDOW + 1.0:g} s after the latest payload time (8 s)")
    plant = {v.name: v.start for v in read_model_description(plant_fmu).modelVariables}
    tau_max = float(next(v.start for v in read_model_description(controller_fmu).modelVariables if v.name == "tau_max"))
    masses = (float(plant["m1"]), float(plant["m2"]))
    q_ref0 = paper_reference(0.0).q
    system = System(components={"plant": plant_fmu, "controller": controller_fmu}, connections=paper_connections(),
                    stop_time=stop_time, step=step)
    return Study(system, [draws(seed, i, masses, q_ref0) for i in range(samples)], (Verdict(tau_max),))


def study(samples: int, seed: int, plant_fmu: str, controller_fmu: str, stop_time: float = 10.0, step: float = 1e-3,
          workers: int | None = None, scheduler: str | None = None, stop: Stop | None = None) -> list[dict]:
    """Every sample's result, in index order; after ``stop.stop()``, the samples finished by then."""
    from fmu_src.trajectory import paper_reference

    chosen = robustness_study(samples, seed, plant_fmu, controller_fmu, stop_time, step)
    q_ref0 = paper_reference(0.0).q
    return [sample_of(r, q_ref0) for r in chosen.run(workers=workers, scheduler=scheduler, stop=stop)]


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
