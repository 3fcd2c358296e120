"""The study of Table 3, entry by entry: how each of the twelve entries moves with each reading
the paper leaves open, measured with the study engine (cosim.studies) on our FMUs.

    python benchmarks/table3_study.py [--workers N] [--json FILE] [--markdown FILE]

A reading is one value the paper does not fix (or prints ambiguously), set otherwise than our
default: APIDSM's boundary-layer width zeta, its dead zone eps, its exponent alpha (alone, and
zeta and eps together), the floor of |y| in its variable gain; ITSM's smoothing of s/||s|| and the
bound of its switching gain (printed d ||tau||, read as d ||tau_eq||); ANFTSM's initial
estimates, which the paper does not give; and for every law the plant's RK4 sub-steps, the phase of the disturbance's 100 Hz
component against the sampling grid, and the sampling period, i.e. how closely the held
(zero-order-hold) torque approaches a continuous controller.  Each run is 2 s, the paper's
horizon, at 1 ms unless the period is the reading.

For each of the three entries that do not match (APIDSM joint 2 ITAE, ITSM joint 1 IAE and
ITAE), the report names every reading that brings it within 3 % of the paper while no one of the
nine that match moves by more than 1 % from our default, and the closest any reading comes.
A reading of one controller's parameter changes only that law's entries; the plant's readings
run all three laws.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cosim.paper.sweeps import PaperFigures
from cosim.paper.system import paper_system
from cosim.paper.table3 import TABLE3
from cosim.studies.study import Study

LAWS = {"APIDSM": "apidsm", "ITSM": "itsm", "ANFTSM": "anftsm"}
ENTRIES = [(law, joint, figure) for law in LAWS for joint in (1, 2) for figure in ("IAE", "ITAE")]
UNMATCHED = [("APIDSM", 2, "ITAE"), ("ITSM", 1, "IAE"), ("ITSM", 1, "ITAE")]
WITHIN, KEPT = 0.03, 0.01  # an unmatched entry within 3 % of the paper; the nine matched moved by at most 1 %
STEP = 1e-3

# (reading, the laws it concerns, [(label, overrides, sampling period)])
READINGS = [
    ("APIDSM boundary layer zeta (0.2)", ["APIDSM"], [(f"zeta = {v:g}", {"controller.zeta": v}, STEP) for v in (0.02, 0.05, 0.1, 0.3, 0.5)]),
    ("APIDSM dead zone eps (0.1)", ["APIDSM"], [(f"eps = {v:g}", {"controller.eps": v}, STEP) for v in (0.001, 0.01, 0.03, 0.3)]),
    ("APIDSM exponent alpha (4)", ["APIDSM"], [(f"alpha = {v:g}", {"controller.alpha": v}, STEP) for v in (1.0, 2.0, 3.0, 5.0, 6.0, 8.0)]),
    ("APIDSM zeta and eps together", ["APIDSM"],
     [(f"zeta = {z:g}, eps = {e:g}", {"controller.zeta": z, "controller.eps": e}, STEP) for z in (0.02, 0.05) for e in (0.001, 0.01)]),
    ("ITSM smoothing of s/||s|| (0.01)", ["ITSM"], [(f"smoothing = {v:g}", {"controller.smoothing": v}, STEP) for v in (0.0, 0.001, 0.1, 0.5)]),
    ("ITSM switching bound d ||tau_eq|| (printed: d ||tau||)", ["ITSM"],
     [("d ||tau||", {"controller.switching_bound": 1}, STEP),
      ("d ||tau||, smoothing = 0", {"controller.switching_bound": 1, "controller.smoothing": 0.0}, STEP)]),
    ("APIDSM floor y_min of |y| in N(s, y) (1e-6, ours)", ["APIDSM"],
     [(f"y_min = {v:g}", {"controller.y_min": v}, STEP) for v in (1e-3, 0.1)]),
    ("ANFTSM initial estimates a_hat(0) (0, not in the paper)", ["ANFTSM"],
     [(f"a_hat0 = ({v:g}, {v:g}, 0)", {"controller.a_hat0[0]": v, "controller.a_hat0[1]": v}, STEP) for v in (1.0, 10.0)]),
    ("plant RK4 sub-steps per 1 ms (2)", list(LAWS), [(f"substeps = {v}", {"plant.substeps": v}, STEP) for v in (1, 4, 16)]),
    ("disturbance 100 Hz phase (0)", list(LAWS),
     [(f"phase = {label}", {"plant.disturbance_phase": v}, STEP) for label, v in (("pi/2", math.pi / 2), ("pi", math.pi),
                                                                                  ("3pi/2", 3 * math.pi / 2))]),
    ("sampling period: the held torque (1 ms)", list(LAWS), [(f"period = {h:g} s", {}, h) for h in (5e-4, 2e-4, 1e-4)]),
]


def run_all(workers: int | None) -> dict:
    """{(law, label or "default"): {(joint, figure): value}}: every run of the study."""
    jobs: dict[tuple[str, float], list[tuple[str, dict]]] = {}
    for law in LAWS:
        jobs.setdefault((law, STEP), []).append(("default", {}))
    for _, laws, settings in READINGS:
        for law in laws:
            for label, overrides, period in settings:
                jobs.setdefault((law, period), []).append((label, overrides))
    values = {}
    for (law, period), items in jobs.items():
        system = paper_system(LAWS[law])
        system.stop_time, system.step = 2.0, period
        names = sorted({name for _, overrides in items for name in overrides}) or ["plant.m2"]
        base = {name: _default(system, name) for name in names}
        points = [{**base, **overrides} for _, overrides in items]
        study = Study(system, points, (PaperFigures(2.0),))
        for (label, _), result in zip(items, study.run(workers=workers)):
            if result["error"]:
                raise SystemExit(f"{law} {label}: {result['error']}")
            iae1, iae2, itae1, itae2 = result["results"][:4]
            values[(law, label)] = {(1, "IAE"): iae1, (2, "IAE"): iae2, (1, "ITAE"): itae1, (2, "ITAE"): itae2}
    return values


def _default(system, name: str):
    from cosim.master.archive import read_fmu_description

    instance, variable = name.split(".", 1)
    v = next(v for v in read_fmu_description(system.components[instance]).modelVariables if v.name == variable)
    return {"Real": float, "Float64": float, "Integer": int, "Int32": int}[v.type](v.start)


def paper(law: str, joint: int, figure: str) -> float:
    return TABLE3[law][f"joint{joint}"][figure]


def analyse(values: dict) -> dict:
    """For each reading's settings: the twelve entries against the paper and against our default,
    whether each unmatched entry comes within 3 % with the nine kept within 1 %."""
    default = {law: values[(law, "default")] for law in LAWS}
    out = {"default": {f"{law} {joint} {figure}": default[law][(joint, figure)] for law, joint, figure in ENTRIES}, "readings": []}
    for reading, laws, settings in READINGS:
        rows = []
        for label, _, _ in settings:
            entries = {}
            for law, joint, figure in ENTRIES:
                value = values[(law, label)][(joint, figure)] if law in laws else default[law][(joint, figure)]
                entries[f"{law} {joint} {figure}"] = {"value": value, "vs_paper": value / paper(law, joint, figure) - 1,
                                                      "vs_default": value / default[law][(joint, figure)] - 1}
            moved = max(abs(entries[f"{law} {j} {f}"]["vs_default"]) for law, j, f in ENTRIES if (law, j, f) not in UNMATCHED)
            fixes = [f"{law} {j} {f}" for law, j, f in UNMATCHED if abs(entries[f"{law} {j} {f}"]["vs_paper"]) <= WITHIN]
            rows.append({"setting": label, "entries": entries, "largest_move_of_the_nine": moved,
                         "brings_within_3pct": fixes, "explains": fixes if moved <= KEPT else []})
        out["readings"].append({"reading": reading, "laws": laws, "settings": rows})
    return out


def markdown(study: dict, seconds: float, command: str) -> str:
    lines = [f"Produced by `{command}` ({seconds:.0f} s here). Each figure is our value against the paper's, in per cent.", ""]
    header = "| reading | setting | " + " | ".join(f"{law} j{j} {f}" for law, j, f in ENTRIES) + " | nine moved by |"
    lines += [header, "|" + "---|" * (len(ENTRIES) + 3)]
    cells = " | ".join(f"{100 * (study['default'][f'{law} {j} {f}'] / paper(law, j, f) - 1):+.1f}" for law, j, f in ENTRIES)
    lines.append(f"| our default | | {cells} | |")
    for reading in study["readings"]:
        for row in reading["settings"]:
            cells = " | ".join(_cell(row["entries"][f"{law} {j} {f}"], law in reading["laws"], (law, j, f) in UNMATCHED)
                               for law, j, f in ENTRIES)
            lines.append(f"| {_escaped(reading['reading'])} | {_escaped(row['setting'])} | {cells} | "
                         f"{100 * row['largest_move_of_the_nine']:.2f} % |")
    lines.append("")
    for law, j, f in UNMATCHED:
        key = f"{law} {j} {f}"
        explaining = [(r["reading"], row["setting"]) for r in study["readings"] for row in r["settings"] if key in row["explains"]]
        near = [(r["reading"], row["setting"], row) for r in study["readings"] for row in r["settings"] if key in row["brings_within_3pct"]]
        best = min(((r["reading"], row["setting"], row["entries"][key]["vs_paper"]) for r in study["readings"] for row in r["settings"]),
                   key=lambda item: abs(item[2]))
        default = study["default"][key] / paper(law, j, f) - 1
        if explaining:
            verdict = "explained by " + "; ".join(f"{reading}: {setting}" for reading, setting in explaining)
        elif near:
            verdict = ("brought within 3 % only at the cost of the matched entries: "
                       + "; ".join(f"{reading}: {setting} (moves one of the nine by {100 * row['largest_move_of_the_nine']:.1f} %)"
                                   for reading, setting, row in near))
        else:
            verdict = "no reading explains it"
        lines.append(f"- **{law} joint {j} {f}** (ours {100 * default:+.1f} %): {verdict}. Closest: {best[0]}, {best[1]}: "
                     f"{100 * best[2]:+.1f} %.")
    return "\n".join(lines) + "\n"


def _escaped(text: str) -> str:
    """Text for a Markdown table cell: its bars (the norms' ||) escaped."""
    return text.replace("|", "\\|")


def _cell(entry: dict, concerned: bool, unmatched: bool) -> str:
    if not concerned:
        return "="
    text = f"{100 * entry['vs_paper']:+.1f}"
    return f"**{text}**" if unmatched and abs(entry["vs_paper"]) <= WITHIN else text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--json", type=Path)
    parser.add_argument("--markdown", type=Path)
    args = parser.parse_args()
    began = time.perf_counter()
    values = run_all(args.workers)
    study = analyse(values)
    seconds = time.perf_counter() - began
    text = markdown(study, seconds, "python benchmarks/table3_study.py")
    print(text)
    if args.json:
        args.json.write_text(json.dumps(study, indent=1) + "\n")
    if args.markdown:
        args.markdown.write_text(text)


if __name__ == "__main__":
    main()
