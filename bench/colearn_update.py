"""One full co-learning update in PyTorch, the same computation as host-trainer's Agent::update.

Twin critics with TD3 targets (target noise 0.2 clipped 0.5), V on the Lyapunov risk over
[s; s'; s_o], the Lyapunov-Q regressed on V(s') - V(s_o), and the policy on -Q1 + alpha*LQ'
every second update, then Polyak steps of the targets. Networks, batch sizes and Adam settings
match host-trainer's defaults for the robot. Prints `updates_per_s=<float>`.

Usage: python3 bench/colearn_update.py --robot point --iters 300
"""

import argparse
import copy
import time

import torch
import torch.nn as nn

SIZES = {  # obs_dim, action_dim, policy/critic hidden, V/LQ hidden, batch
    "sweeping": (2, 2, [32, 32], [64, 64], 128),
    "point": (14, 2, [64, 64], [64, 64], 256),
    "car": (26, 2, [128, 128], [128, 128], 256),
}


def mlp(inp, hidden, out, tanh=False):
    layers, last = [], inp
    for h in hidden:
        layers += [nn.Linear(last, h), nn.ReLU()]
        last = h
    layers.append(nn.Linear(last, out))
    if tanh:
        layers.append(nn.Tanh())
    return nn.Sequential(*layers)


class Colearn:
    def __init__(self, od, ad, hidden, lhidden):
        self.actor = mlp(od, hidden, ad, tanh=True)
        self.q = [mlp(od + ad, hidden, 1) for _ in range(2)]
        self.v = mlp(od, lhidden, 1)
        self.lq = mlp(od + ad, lhidden, 1)
        self.actor_t = copy.deepcopy(self.actor)
        self.q_t = [copy.deepcopy(q) for q in self.q]
        self.lq_t = copy.deepcopy(self.lq)
        adam = lambda m: torch.optim.Adam(m.parameters(), lr=1e-3)
        self.opt_actor, self.opt_q = adam(self.actor), [adam(q) for q in self.q]
        self.opt_v, self.opt_lq = adam(self.v), adam(self.lq)
        self.sink = torch.zeros(1, od)
        self.updates = 0

    def clip_step(self, opt, module):
        torch.nn.utils.clip_grad_norm_(module.parameters(), 10.0)
        opt.step()

    def update(self, s, a, r, s2, term):
        with torch.no_grad():
            noise = (torch.randn_like(a) * 0.2).clamp(-0.5, 0.5)
            a2 = (self.actor_t(s2) + noise).clamp(-1, 1)
            x2 = torch.cat([s2, a2], 1)
            y = r + 0.99 * (1 - term) * torch.min(self.q_t[0](x2), self.q_t[1](x2))
        x = torch.cat([s, a], 1)
        for q, opt in zip(self.q, self.opt_q):
            opt.zero_grad()
            loss = ((q(x) - y) ** 2).mean()
            loss.backward()
            self.clip_step(opt, q)
        n = s.shape[0]
        out = self.v(torch.cat([s, s2, self.sink], 0))
        sink = out[2 * n]
        vs, vn = out[:n] - sink, out[n:2 * n] - sink
        risk = (torch.relu(-vs) + torch.relu(-vn) + torch.relu(vn - vs)).mean()
        self.opt_v.zero_grad()
        risk.backward()
        self.clip_step(self.opt_v, self.v)
        with torch.no_grad():
            target = self.v(s2) - self.v(self.sink)
        self.opt_lq.zero_grad()
        lq_loss = ((self.lq(x) - target) ** 2).mean()
        lq_loss.backward()
        self.clip_step(self.opt_lq, self.lq)
        self.updates += 1
        if self.updates % 2 == 0:
            pa = self.actor(s)
            xa = torch.cat([s, pa], 1)
            loss = (-self.q[0](xa) + 0.2 * self.lq_t(xa)).mean()
            self.opt_actor.zero_grad()
            loss.backward()
            self.clip_step(self.opt_actor, self.actor)
            with torch.no_grad():
                pairs = [(self.actor_t, self.actor), (self.lq_t, self.lq)] + list(zip(self.q_t, self.q))
                for t, src in pairs:
                    for pt, ps in zip(t.parameters(), src.parameters()):
                        pt.mul_(0.995).add_(ps, alpha=0.005)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--robot", default="point", choices=SIZES)
    p.add_argument("--iters", type=int, default=300)
    p.add_argument("--batch-size", type=int)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    od, ad, hidden, lhidden, batch = SIZES[args.robot]
    batch = args.batch_size or batch
    agent = Colearn(od, ad, hidden, lhidden)
    buf = 10_000
    data = (torch.randn(buf, od), torch.rand(buf, ad) * 2 - 1, torch.randn(buf, 1), torch.randn(buf, od),
            (torch.rand(buf, 1) < 0.01).float())

    def step():
        idx = torch.randint(0, buf, (batch,))
        agent.update(*(d[idx] for d in data))

    for _ in range(max(1, args.iters // 10)):
        step()
    t = time.perf_counter()
    for _ in range(args.iters):
        step()
    ups = args.iters / (time.perf_counter() - t)
    print(f"robot={args.robot} batch={batch} threads={args.threads} torch={torch.__version__} updates_per_s={ups:.1f}")


if __name__ == "__main__":
    main()
