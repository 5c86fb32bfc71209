"""Would the previous action make the carried planner's labels learnable?

Session 15's distilled policies could not fit the carried-plan MPPI's actions (experiments/notes/race-diary.md, "A
planner on the simulator, distilled"): the label is mostly the plan the planner carries, which
the observation does not show. That plan changes little from one step to the next, so the
previous executed action carries most of it. This fits a fresh MLP (2 × 256, ELU, Adam 1e-3,
150 epochs) to the planned actions (clipped to [-1, 1]) from the observation alone and from the
observation plus the previous executed action, holding out whole flights (an eighth, at least
2; `SPLIT` seeds which), and prints the squared errors per entry, with `a_t = a_(t-1)` as a
baseline. Only datasets whose every step flew the planned action are valid here (no
`--policy-share`), e.g. `runs/mppi/d0_s100.npz` and `d0_s200.npz`, written by the commands in
`experiments/results/mppi/plan_d0_*.log`.

    [SPLIT=0] python experiments/scripts/mppi-previous-action.py DATASET.npz...
"""

from __future__ import annotations

import os
import sys

import numpy as np
import torch


def load(paths: list[str]) -> tuple[np.ndarray, ...]:
    obs, prev, act, eps = [], [], [], []
    offset = 0
    for p in paths:
        with np.load(p) as d:
            ep = d["episode"] + offset
            offset = int(ep.max()) + 1
            a = np.clip(d["action"], -1, 1)
            same = np.r_[False, ep[1:] == ep[:-1]]
            pa = np.clip(d["policy_action"], -1, 1)  # an episode's first step: the policy's own stands in
            pa[1:][same[1:]] = a[:-1][same[1:]]
            obs.append(d["obs"]), prev.append(pa), act.append(a), eps.append(ep)
    return tuple(np.concatenate(x) for x in (obs, prev, act, eps))


def fit(x: np.ndarray, y: np.ndarray, val: np.ndarray, epochs: int = 150) -> tuple[float, float]:
    """Final training and validation squared error per entry of a fresh MLP."""
    torch.manual_seed(0)
    xt, yt = torch.tensor(x[~val], dtype=torch.float32), torch.tensor(y[~val])
    xv, yv = torch.tensor(x[val], dtype=torch.float32), torch.tensor(y[val])
    net = torch.nn.Sequential(torch.nn.Linear(x.shape[1], 256), torch.nn.ELU(), torch.nn.Linear(256, 256),
                              torch.nn.ELU(), torch.nn.Linear(256, y.shape[1]))
    opt = torch.optim.Adam(net.parameters(), 1e-3)
    for _ in range(epochs):
        perm = torch.randperm(len(xt))
        for i in range(0, len(xt), 512):
            b = perm[i:i + 512]
            loss = ((net(xt[b]) - yt[b]) ** 2).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        return ((net(xt) - yt) ** 2).mean().item(), ((net(xv) - yv) ** 2).mean().item()


def main() -> None:
    torch.set_num_threads(2)
    obs, prev, act, eps = load(sys.argv[1:])
    flights = np.unique(eps)
    rng = np.random.default_rng(int(os.environ.get("SPLIT", "0")))
    held = rng.choice(flights, max(2, len(flights) // 8), replace=False)
    val = np.isin(eps, held)
    mu, sd = obs[~val].mean(0), obs[~val].std(0) + 1e-3
    obs_n = (obs - mu) / sd
    print(f"{len(act)} steps, {len(flights)} flights, {len(held)} held out")
    print(f"a_t = a_(t-1):           validation {((prev[val] - act[val]) ** 2).mean():.5f}")
    print("observation:             training %.5f, validation %.5f" % fit(obs_n, act, val))
    print("+ previous action:       training %.5f, validation %.5f" % fit(np.concatenate([obs_n, prev], 1), act, val))


if __name__ == "__main__":
    main()
