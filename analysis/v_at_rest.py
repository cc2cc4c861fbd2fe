"""V of a saved float network at rest states of the point robot.

The robot at rest reads accelerometer (0, 0, 9.81), zero gyro and
velocimeter, and magnetometer (-0.5 sin psi, -0.5 cos psi, 0): this prints V
at such states for a few headings psi and goal distances, beside V at the
training sink (magnetometer 0). Usage:

    python3 analysis/v_at_rest.py models/trained/point/v.json
"""

import json
import math
import sys


def evaluate(net, x):
    layers = net["layers"]
    for i, layer in enumerate(layers):
        n, w, b = layer["inputs"], layer["weight"], layer["bias"]
        y = [sum(w[o * n + k] * x[k] for k in range(n)) + b[o] for o in range(layer["outputs"])]
        x = [max(0.0, t) for t in y] if i < len(layers) - 1 else y
    return x[0]


def rest(goal, psi):
    return [goal, 0.0, 0.0, 0.0, 9.81, 0.0, 0.0, 0.0,
            -0.5 * math.sin(psi), -0.5 * math.cos(psi), 0.0, 0.0, 0.0, 0.0]


def main():
    net = json.load(open(sys.argv[1]))
    goals = [0.0, 0.01, 0.2, 0.49]
    print("| heading psi | " + " | ".join(f"goal {g} m" for g in goals) + " |")
    print("|---" * (len(goals) + 1) + "|")
    for psi in [0.0, 0.79, 1.57, 2.33, 3.14]:
        print(f"| {psi} | " + " | ".join(f"{evaluate(net, rest(g, psi)):.3f}" for g in goals) + " |")
    sink = [0.0] * 14
    sink[4] = 9.81
    print(f"\nV(s_o) = {evaluate(net, sink):.2e}")


if __name__ == "__main__":
    main()
