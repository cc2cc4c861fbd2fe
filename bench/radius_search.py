"""The radius table's batched projected gradient ascent (host-trainer
`radius/search.rs`) in PyTorch, to compare its speed with the Rust build.

Same work as one `certify` table search for the point robot: 64 keys x 1024
starts = 65,536 rows through a [14, 64, 64, 1] ReLU V, 200 normalised steps in
box units with a geometric step decay, the Eq. 8-9 penalty, projection to the
box and best-feasible tracking. The network is V from
`models/trained/point/v.json` when it exists, else a random one of that shape
(the time depends on the shape only).

    python3 bench/radius_search.py [--threads 2] [--repeats 3]
"""

import argparse
import json
import math
import pathlib
import time

import torch


def load_v(path):
    if not path.exists():
        torch.manual_seed(0)
        return torch.nn.Sequential(
            torch.nn.Linear(14, 64), torch.nn.ReLU(),
            torch.nn.Linear(64, 64), torch.nn.ReLU(),
            torch.nn.Linear(64, 1)), "random [14,64,64,1]"
    net = json.loads(path.read_text())
    mods = []
    for i, layer in enumerate(net["layers"]):
        lin = torch.nn.Linear(layer["inputs"], layer["outputs"])
        with torch.no_grad():
            lin.weight.copy_(torch.tensor(layer["weight"]).view(layer["outputs"], layer["inputs"]))
            lin.bias.copy_(torch.tensor(layer["bias"]))
        mods.append(lin)
        if i + 1 < len(net["layers"]):
            mods.append(torch.nn.ReLU())
    return torch.nn.Sequential(*mods), str(path)


def search(v, lo, hi, levels, beta, iterations=200, step_start=0.2, step_end=1e-3):
    rows = levels.shape[0]
    half = 0.5 * (hi - lo)
    x = lo + (hi - lo) * torch.rand(rows, lo.shape[0])
    best = x.clone()
    best_norm = torch.full((rows,), -math.inf)
    ratio = (step_end / step_start) ** (1.0 / (iterations - 1))
    step = step_start
    for t in range(iterations + 1):
        x.requires_grad_(True)
        value = v(x).squeeze(1)
        norm = torch.linalg.vector_norm(x[:, :2], dim=1)
        feasible = value <= levels
        with torch.no_grad():
            better = feasible & (norm > best_norm)
            best[better] = x[better]
            best_norm[better] = norm[better]
        if t == iterations:
            break
        objective = norm + beta * torch.clamp(levels - value, max=0.0)
        (grad,) = torch.autograd.grad(objective.sum(), x)
        with torch.no_grad():
            scaled = grad * half
            length = torch.linalg.vector_norm(scaled, dim=1, keepdim=True).clamp_min(1e-30)
            x = torch.clamp(x + step * half * scaled / length, lo, hi)
        step *= ratio
    return best


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--keys", type=int, default=64)
    parser.add_argument("--starts", type=int, default=1024)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    v, source = load_v(pathlib.Path("models/trained/point/v.json"))
    for p in v.parameters():
        p.requires_grad_(False)
    lo = torch.tensor([-1.0, -1.0] + [-5.0] * 12)
    hi = torch.tensor([1.0, 1.0] + [5.0] * 12)
    keys = torch.linspace(0.05, 5.0, args.keys)
    levels = keys.repeat_interleave(args.starts)
    times, cpu = [], []
    for _ in range(args.repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        search(v, lo, hi, levels, beta=5.0)
        times.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    print(f"torch {torch.__version__}, {args.threads} threads, V {source}, "
          f"{args.keys} keys x {args.starts} starts, 200 steps: "
          f"best wall {min(times):.2f} s (runs {', '.join(f'{t:.2f}' for t in times)}), "
          f"best CPU {min(cpu):.2f} s")


if __name__ == "__main__":
    main()
