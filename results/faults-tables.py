#!/usr/bin/env python3
"""The fault tables of results/faults.md, from results/faults.csv.

    python3 results/faults-tables.py [results/faults.csv]

Prints one markdown table per robot: the checks-on row of each cell, with
the checks-off safety violation and reach beside it.
"""
import csv
import sys

COLUMNS = ("level", "fault", "safety violation", "reach", "Hold", "Fault", "V-rise alarms",
           "circle alarms", "frozen alarms", "episodes alarmed", "collisions alarmed",
           "checks off: safety violation", "checks off: reach", "wall s")


def table(rows, robot):
    cells = {(r["level"], r["fault"], r["checks"]): r for r in rows if r["robot"] == robot}
    keys = [(r["level"], r["fault"]) for r in rows if r["robot"] == robot and r["checks"] == "on"]
    print("| " + " | ".join(COLUMNS) + " |")
    print("|" + "---|" * len(COLUMNS))
    for level, fault in keys:
        on, off = cells[(level, fault, "on")], cells.get((level, fault, "off"), {})
        collisions = round(float(on["safety_violation"]) * 100)
        alarmed = f"{on['alarmed_collisions']} of {collisions}" if collisions else "–"
        print("| " + " | ".join([
            level, fault, on["safety_violation"], on["reach_rate"], on["holds"], on["faults"],
            on["lyapunov_alarms"], on["circle_alarms"], on["frozen_alarms"],
            on["alarmed_episodes"], alarmed, off.get("safety_violation", "–"),
            off.get("reach_rate", "–"), on["wall_s"]]) + " |")


def main():
    path = sys.argv[1] if len(sys.argv) > 1 else "results/faults.csv"
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for robot in dict.fromkeys(r["robot"] for r in rows):
        print(f"\n{robot}\n")
        table(rows, robot)


if __name__ == "__main__":
    main()
