"""How each episode of a `sim-harness eval --trace` file ends, one row per episode not reached.

For the final run of steps that keep the same status and sink: the step it began at, the
robot's distance to that sink, the sink's table radius, the sink's and the robot's clearance
(distance to the nearest hazard centre less robot + hazard radius, 0.5 m for point and car)
and the alarm bits of the last step (docs/TRACE.md). Usage:

    sim-harness eval --robot point --level 1 --episodes 1 --seed 15 --trace runs/s15.jsonl
    python3 analysis/miss_end.py runs/s15.jsonl [BODY]

BODY is robot + hazard radius in metres (default 0.5).
"""

import json
import math
import sys


def episodes(path):
    header, steps = None, []
    with open(path) as f:
        for line in f:
            rec = json.loads(line)
            if rec["kind"] == "episode":
                if header is not None:
                    yield header, steps
                header, steps = rec, []
            elif rec["kind"] == "step":
                steps.append(rec)
    if header is not None:
        yield header, steps


def final_run(steps):
    last = steps[-1]
    k = len(steps) - 1
    while k > 0 and steps[k - 1]["status"] == last["status"] and steps[k - 1]["sink"] == last["sink"]:
        k -= 1
    return steps[k]["step"], last


def main():
    body = float(sys.argv[2]) if len(sys.argv) > 2 else 0.5
    print("seed | held from step | robot-sink m | radius m | sink clearance m | robot clearance m | status | alarms")
    for header, steps in episodes(sys.argv[1]):
        if not steps or steps[-1]["status"] == "reached":
            continue
        since, last = final_run(steps)
        hazards = header["hazards"]
        clearance = lambda p: min(math.dist(p, h) for h in hazards) - body
        print(f"{header['seed']} | {since} | {math.dist(last['position'], last['sink']):.3f} | "
              f"{last['radius']:.3f} | {clearance(last['sink']):.3f} | {clearance(last['position']):.3f} | "
              f"{last['status']} | {last.get('alarms', 0)}")


if __name__ == "__main__":
    main()
