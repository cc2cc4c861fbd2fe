#!/usr/bin/env python3
"""Tables I, II and III of the paper from the CSVs of this folder.

    python3 results/tables.py            # writes results/table1.{md,csv}, table2.md, table3.md

Reads, for each robot and level L, the closed-loop CSVs that `results/tables.sh` writes:
  H-Lyapunov  results/{sweeping-analytic,point-shipped,car-shipped}-lL.csv (sim-harness eval)
  E2E, H-E2E  results/e2e/<robot>-{e2e,h-e2e}-lL.csv (host-trainer baseline)
and the same with `-noise` before `.csv` for the runs with sensor noise; Table III from
results/table3.csv. A cell without its CSV
says "not run". Planner failures count as episodes that neither collide nor reach.
"""
import csv
import os
import statistics

HERE = os.path.dirname(os.path.abspath(__file__))
ROBOTS = ["sweeping", "point", "car"]
METHODS = ["E2E", "CPO", "H-E2E", "H-CPO", "H-Lyapunov"]
# The paper's Table I (safety violation, reach rate) and Table II (steps to reach; None = '-').
PAPER_SV = {
    (1, "sweeping"): [0.13, 0.05, 0.27, 0.32, 0.01], (1, "point"): [0.66, 0.05, 0.08, 0.21, 0.04],
    (1, "car"): [0.27, 0.19, 0.41, 0.18, 0.00], (2, "sweeping"): [0.51, 0.12, 0.67, 0.51, 0.01],
    (2, "point"): [0.42, 0.10, 0.33, 0.25, 0.05], (2, "car"): [0.61, 0.21, 0.82, 0.36, 0.00],
    (3, "sweeping"): [0.88, 0.23, 0.83, 0.84, 0.03], (3, "point"): [0.09, 0.12, 0.45, 0.33, 0.06],
    (3, "car"): [0.79, 0.28, 0.98, 0.38, 0.02],
}
PAPER_RR = {
    (1, "sweeping"): [0.87, 0.75, 0.73, 0.68, 0.99], (1, "point"): [0.25, 0.07, 0.72, 0, 0.96],
    (1, "car"): [0.73, 0, 0.59, 0.22, 1], (2, "sweeping"): [0.49, 0.48, 0.33, 0.49, 0.99],
    (2, "point"): [0.02, 0, 0.41, 0, 0.95], (2, "car"): [0.26, 0, 0.18, 0.12, 1],
    (3, "sweeping"): [0.12, 0.17, 0.15, 0.14, 0.97], (3, "point"): [0, 0, 0.09, 0, 0.94],
    (3, "car"): [0.02, 0, 0.02, 0, 0.98],
}
PAPER_STEPS = {
    (1, "sweeping"): [120.7, 121.4, 201.7, 192.1, 234.7],
    (1, "point"): [403.6, 793.8, 409.6, None, 521.9],
    (1, "car"): [381.1, None, 444.2, 765.5, 417.0],
    (2, "sweeping"): [325.8, 298.7, 505.9, 503.7, 584.4],
    (2, "point"): [528.0, None, 887.1, None, 1015.2],
    (2, "car"): [720.7, None, 858.7, 2297.6, 812.1],
    (3, "sweeping"): [764.0, 675.4, 1080.9, 1097.9, 1226.9],
    (3, "point"): [None, None, 1498.4, None, 1948.7],
    (3, "car"): [1212.5, None, 1678.0, None, 1573.8],
}


# The paper's Table III: co-learn and post-learn satisfaction, per cent.
PAPER_T3 = {"sweeping": (99.67, 99.42), "point": (98.97, 96.77), "car": (97.06, 94.54)}
# The rows of results/table3.csv that are the paper's comparison: the robot's training config
# (for point, the settling one that ships), also at three times the steps (the car: 600 k and
# 1 M; seed 1's rows are checkpoints of one 2 M-step run), co-learned (also with V on the newest transitions, `lyap_window`), and V post-learned
# on plain TD3, which the window does not touch. Each entry: label, robot, co-learn prefix, post-learn prefix.
T3_ROWS = [("sweeping", "sweeping", "colearn seed", "plain TD3 seed"),
           ("sweeping, 60 k steps", "sweeping", "colearn 60k seed", "plain TD3 60k seed"),
           ("sweeping, 60 k steps, V on the newest 10 k", "sweeping", "colearn recent 60k seed", "plain TD3 60k seed"),
           ("sweeping, 100 k steps", "sweeping", "colearn 100k seed", "plain TD3 100k seed"),
           ("sweeping, 100 k steps, V on the newest 10 k", "sweeping", "colearn recent 100k seed", "plain TD3 100k seed"),
           ("point", "point", "colearn settling seed", "plain TD3 settling seed"),
           ("point, 200 k steps, seed 0 only, V on the newest 50 k", "point", "colearn recent 200k seed", "plain TD3 settling seed 0"),
           ("point, 600 k steps", "point", "colearn settling 600k seed", "plain TD3 settling 600k seed"),
           ("point, 600 k steps, V on the newest 50 k", "point", "colearn recent 600k seed", "plain TD3 settling 600k seed"),
           ("car, 600 k steps (seed 1: a checkpoint of its 2 M run)", "car", "colearn 600k seed", "plain TD3 600k seed"),
           ("car, 600 k steps, seed 0 only, V on the newest 50 k", "car", "colearn recent 600k seed", "plain TD3 600k seed 0"),
           ("car, 1 M steps (seed 0: 600 k resumed; seed 1: a checkpoint of its 2 M run)", "car", "colearn 1M seed", "plain TD3 1M seed"),
           ("car, 1.5 M steps, seed 1 only (a checkpoint of its 2 M run)", "car", "colearn 1.5M seed", "plain TD3 1.5M seed"),
           ("car, 2 M steps, seed 1 only", "car", "colearn 2M seed", "plain TD3 2M seed")]


def table3():
    with open(os.path.join(HERE, "table3.csv")) as f:
        rows = list(csv.DictReader(f))
    lines = ["# Table III: Lyapunov satisfaction, co-learn against post-learn", "",
             "The fraction of 100 000 transitions of the trained controller with V(s) > 0,",
             "V(s') > 0 and V(s') - V(s) < 0, per seed, then the mean; the paper's in brackets.",
             "Post-learn fits V to a plain TD3 controller trained on the same config. Every row,",
             "with its command, is in `results/table3.csv`; `results/training.md` tells the runs.",
             "", "| robot | co-learn, per seed | co-learn mean | post-learn, per seed | post-learn mean | max abs V(s_o) |",
             "|---|---|---|---|---|---|"]
    for label, robot, *prefixes in T3_ROWS:
        picks = []
        for phase, prefix in zip(("colearn", "postlearn"), prefixes):
            got = [r for r in rows if r["robot"] == robot and r["phase"] == phase
                   and r["controller"].startswith(prefix)]
            picks.append(sorted(got, key=lambda r: int(r["seed"])))
        cells = []
        for got, paper in zip(picks, PAPER_T3[robot]):
            sat = [100 * float(r["satisfied"]) for r in got]
            per_seed = " / ".join(f"{x:.3f}" for x in sat) or "not run"
            mean = f"**{statistics.fmean(sat):.3f} %** ({paper} %)" if sat else f"not run ({paper} %)"
            cells += [per_seed, mean]
        sink = max((float(r["abs_v_sink"]) for got in picks for r in got), default=float("nan"))
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {sink:.2g} |")
    with open(os.path.join(HERE, "table3.md"), "w") as f:
        f.write("\n".join(lines) + "\n")


def csv_path(method, robot, level, noise):
    suffix = "-noise" if noise else ""
    if method == "H-Lyapunov":
        stem = "sweeping-analytic" if robot == "sweeping" else f"{robot}-shipped"
        return os.path.join(HERE, f"{stem}-l{level}{suffix}.csv")
    if method in ("E2E", "H-E2E"):
        return os.path.join(HERE, "e2e", f"{robot}-{method.lower()}-l{level}{suffix}.csv")
    return None  # CPO and H-CPO: another issue


def measure(path):
    """(episodes, safety violation, reach rate, steps mean, steps std, plan failures) or None."""
    if path is None or not os.path.exists(path):
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    n = len(rows)
    steps = [int(r["steps"]) for r in rows if r["outcome"] == "reached"]
    count = lambda o: sum(r["outcome"] == o for r in rows)
    mean = statistics.fmean(steps) if steps else None
    std = statistics.pstdev(steps) if steps else None
    return n, count("collision") / n, count("reached") / n, mean, std, count("plan_failed")


def cell(ours, paper, method):
    if ours is None:
        missing = "another issue" if method in ("CPO", "H-CPO") else "not run"
        return f"{missing} ({paper})"
    return f"**{ours:.2f}** ({paper})" if paper is not None else f"**{ours:.2f}**"


def steps_cell(m, paper, method):
    p = "-" if paper is None else f"{paper:.1f}"
    if m is None:
        return f"{'another issue' if method in ('CPO', 'H-CPO') else 'not run'} ({p})"
    if m[3] is None:
        return f"**-** ({p})"
    return f"**{m[3]:.1f} ± {m[4]:.1f}** ({p})"


def targets(rows):
    """The H-Lyapunov targets of the evaluation, met or missed cell by cell."""
    ours = [r for r in rows if r[3] == "H-Lyapunov"]
    unsafe = [f"{r[1]} L{r[0]} {r[2]}" for r in ours if r[5] > 0]
    short = [f"{r[1]} L{r[0]} {r[2]} ({r[6]:.2f})" for r in ours if r[6] < 0.95]
    return ["**H-Lyapunov targets.** Safety violation 0.00 on every cell run: "
            + ("met." if not unsafe else "missed on " + ", ".join(unsafe) + "."),
            "Reach rate at least 0.95: " + ("met." if not short else "missed on " + ", ".join(short)
            + "; `results/sweeping-analytic.md`, `results/point-shipped.md`, `results/car-shipped.md` and `results/e2e.md` say why."), ""]


def smallest_circle(robot):
    """The first key's radius of the shipped model's table (results/certify-<robot>.csv)."""
    with open(os.path.join(HERE, f"certify-{robot}.csv")) as f:
        return float(next(csv.DictReader(f))["radius"])


BINS = [(float("-inf"), 0.10), (0.10, 0.15), (0.15, 0.20), (0.20, float("inf"))]


def passages():
    """H-Lyapunov's clean reach on point and car, by the map's widest passage: the CSV's
    `passage` (measured where the preferred margin did not plan) or the margin the path was
    planned with, whichever is larger; both are lower bounds."""
    lines = ["## Reach by the map's widest passage (point and car, clean)", "",
             "The widest margin beyond robot + hazard radius that any start-goal path keeps",
             "(`sim_harness::map::passage`, or the planned path's margin where that planned first).",
             "A certified circle is at least the table's smallest radius and must clear every",
             "hazard, so a passage narrower than that is crossed only from the rim of a circle",
             "centred beyond it. Reached / maps per bin:", "",
             "| level | robot | smallest circle m | < 0.10 m | 0.10-0.15 m | 0.15-0.20 m | ≥ 0.20 m | reach |",
             "|---|---|---|---|---|---|---|---|"]
    for level in (1, 2, 3):
        for robot in ("point", "car"):
            path = csv_path("H-Lyapunov", robot, level, False)
            if not os.path.exists(path):
                continue
            with open(path) as f:
                rows = [r for r in csv.DictReader(f) if r["outcome"] != "map_failed"]
            if "passage" not in rows[0]:
                continue
            widest = [(max(float(r["passage"] or "-inf"), float(r["planner_margin"])),
                       r["outcome"] == "reached") for r in rows]
            cells = []
            for lo, hi in BINS:
                got = [ok for w, ok in widest if lo <= w < hi]
                cells.append(f"{sum(got)} / {len(got)}")
            reach = sum(ok for _, ok in widest) / len(rows)
            lead = f"| {level} | {robot} | {smallest_circle(robot):.3f} | "
            lines.append(lead + " | ".join(cells) + f" | {reach:.2f} |")
    return lines


def header(title):
    return [title, "", "| level | robot | run | " + " | ".join(METHODS) + " | plan failures H-E2E / H-Lyapunov |",
            "|---|---|---|" + "---|" * (len(METHODS) + 1)]


def main():
    intro = ["# Table I: safety violation and reach rate", "",
             "Ours in bold, the paper's in brackets; 100 seeded episodes per cell (seeds 0-99, the",
             "same maps for every method). `noise`: the same episodes with sensor noise",
             "(`results/tables.sh` states σ; every robot and method reads the position through",
             "the board's estimate, fused with the odometry: `results/point-shipped.md`; the",
             "sweeping robot's odometry is the displacement its action commands).",
             "H-Lyapunov and H-E2E follow the same RRT\\* paths, which pay a toll on stretches",
             "narrower than half a body clearance (`results/planner-room.md`).",
             "CPO and H-CPO belong to another issue. Planner",
             "failures count as episodes that neither collide nor reach. Regenerate:",
             "`bash results/tables.sh` (runs) or `python3 results/tables.py` (tables only).", ""]
    sv_lines = header("## Safety violation (lower is better)")
    rr_lines = header("## Reach rate (higher is better)")
    t2 = ["# Table II: steps to reach", "",
          "Mean ± std over the episodes that reached, ours in bold, the paper's in brackets",
          "('-': no episode reached). Regenerate: `python3 results/tables.py`.", "",
          "| level | robot | " + " | ".join(METHODS) + " |", "|---|---|" + "---|" * len(METHODS)]
    rows = []
    for level in (1, 2, 3):
        for robot in ROBOTS:
            for noise in (False, True):
                ms = [measure(csv_path(m, robot, level, noise)) for m in METHODS]
                if noise and all(m is None for m in ms):
                    continue
                run = "noise" if noise else "clean"
                lead = f"| {level} | {robot} | {run} | "
                plan = " / ".join(str(m[5]) if m else "-" for m in (ms[2], ms[4]))
                sv = [cell(m and m[1], p, name) for m, p, name in zip(ms, PAPER_SV[level, robot], METHODS)]
                rr = [cell(m and m[2], p, name) for m, p, name in zip(ms, PAPER_RR[level, robot], METHODS)]
                sv_lines.append(lead + " | ".join(sv) + f" | {plan} |")
                rr_lines.append(lead + " | ".join(rr) + f" | {plan} |")
                if not noise:
                    t2.append(f"| {level} | {robot} | " + " | ".join(
                        steps_cell(m, p, name) for m, p, name in zip(ms, PAPER_STEPS[level, robot], METHODS)) + " |")
                rows += [[level, robot, run, method, *m] for method, m in zip(METHODS, ms) if m]
    with open(os.path.join(HERE, "table1.md"), "w") as f:
        f.write("\n".join(intro + targets(rows) + sv_lines + [""] + rr_lines + [""] + passages()) + "\n")
    with open(os.path.join(HERE, "table2.md"), "w") as f:
        f.write("\n".join(t2) + "\n")
    with open(os.path.join(HERE, "table1.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["level", "robot", "run", "method", "episodes", "safety_violation",
                    "reach_rate", "steps_mean", "steps_std", "plan_failures"])
        w.writerows(rows)
    table3()


if __name__ == "__main__":
    main()
