"""How far the robot stays from a held sink, from a `sim-harness eval --trace` file.

Over the steps whose status is `hold`: the median (and 10th / 90th percentile) distance
between the robot and the sink it holds, the median table radius of that sink, and the
median distance moved per step over all steps. Usage:

    sim-harness eval --robot point --level 1 --episodes 30 --seed 0 --trace runs/l1.jsonl
    python3 analysis/hold_distance.py runs/l1.jsonl
"""

import json
import math
import sys


def quantile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def summarise(path):
    held, radii, moves, previous = [], [], [], None
    with open(path) as f:
        for line in f:
            step = json.loads(line)
            if step["kind"] != "step":
                continue
            p, s = step["position"], step["sink"]
            if previous and previous[0] == step["episode"]:
                moves.append(math.dist(p, previous[1]))
            previous = (step["episode"], p)
            if step["status"] == "hold":
                held.append(math.dist(p, s))
                radii.append(step["radius"])
    if not held:
        return f"{path}: no held step"
    return (f"{path}: {len(held)} held steps, distance to the sink median {quantile(held, .5):.3f} m "
            f"(p10 {quantile(held, .1):.3f}, p90 {quantile(held, .9):.3f}), radius median "
            f"{quantile(radii, .5):.3f} m, step length median {quantile(moves, .5):.4f} m")


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        print(summarise(arg))
