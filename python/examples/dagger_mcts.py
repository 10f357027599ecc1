"""Behaviour cloning with DAgger from MCTS labels, in PyTorch, exported as a
TorchScript policy that `wtln table` runs as a row of its own.

    python python/examples/dagger_mcts.py --out /tmp/mine.pt

The policy picks one of the 17 × 17 points δ of the action square (the
`grid` action form) from the observation; infeasible points are masked
out, inside the exported module too (its `forward` takes the feasibility as
a sixth input, see `src/learned/mod.rs`), so it keeps its mask in the table.
DAgger (Ross et al., 2011): round 0 follows MCTS; in round i the policy
drives, except that each step follows MCTS with probability β_i = βⁱ; every
visited state is labelled with MCTS's δ, snapped to the nearest feasible
point, and the policy is retrained on everything gathered so far.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

import wtln

#: Width of the h and c tensors of the `.pt` contract (`torchscript_lstm_hidden`
#: in planners/learned.toml); this policy has no memory and passes them through.
LSTM_HIDDEN = 128


class GridPolicy(nn.Module):
    """Two small convolutional encoders (belief maps, egocentric grid) and an
    MLP over them and the robot state, giving one logit per grid point."""

    def __init__(self, map_channels: int, points: int):
        super().__init__()
        self.maps = nn.Sequential(
            nn.Conv2d(map_channels, 16, 3), nn.ReLU(), nn.Conv2d(16, 32, 3, stride=2), nn.ReLU(), nn.Flatten()
        )
        self.local = nn.Sequential(
            nn.Conv2d(1, 8, 5, stride=2), nn.ReLU(), nn.Conv2d(8, 16, 3, stride=2), nn.ReLU(), nn.Flatten()
        )
        width = 32 * 8 * 8 + 16 * 8 * 8 + 6
        self.head = nn.Sequential(nn.Linear(width, 256), nn.ReLU(), nn.Linear(256, points))

    def forward(self, maps, local, state, feasible):
        x = torch.cat([self.maps(maps), self.local(local), state], dim=1)
        logits = self.head(x)
        return logits.masked_fill(feasible < 0.5, -1e9)


class Exported(nn.Module):
    """The `.pt` contract: (maps, local, state, h, c, feasible) → (δ, h, c)."""

    def __init__(self, policy: GridPolicy, points_per_side: int, half_extent_m: float):
        super().__init__()
        self.policy = policy
        side = torch.linspace(-half_extent_m, half_extent_m, points_per_side)
        # Point k = (row, col) with row = δy, column = δx.
        dy, dx = torch.meshgrid(side, side, indexing="ij")
        self.register_buffer("deltas", torch.stack([dx.flatten(), dy.flatten()], dim=1))

    def forward(self, maps, local, state, h, c, feasible):
        k = self.policy(maps, local, state, feasible).argmax(dim=1)
        return self.deltas[k], h, c


def nearest_feasible(delta: np.ndarray, feasible: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Index of the feasible grid point nearest to each δ."""
    d2 = ((points[None, :, :] - delta[:, None, :]) ** 2).sum(axis=2)
    d2[feasible < 0.5] = np.inf
    return d2.argmin(axis=1)


def act(policy: GridPolicy, obs: dict) -> np.ndarray:
    with torch.no_grad():
        t = {k: torch.from_numpy(v) for k, v in obs.items()}
        return policy(t["maps"], t["local"], t["state"], t["feasible"]).argmax(dim=1).numpy()


def collect(envs, policy, obs, steps, beta, points, rng, bar):
    """`steps` batch steps; returns the observations and expert labels."""
    data = {k: [] for k in obs}
    labels = []
    for _ in range(steps):
        expert = nearest_feasible(envs.call("expert", "mcts"), obs["feasible"], points)
        for k in data:
            data[k].append(obs[k])
        labels.append(expert)
        mine = act(policy, obs)
        follow = rng.random(envs.num_envs) < beta
        obs, *_ = envs.step(np.where(follow, expert, mine))
        bar.update(envs.num_envs)
    return obs, {k: np.concatenate(v) for k, v in data.items()}, np.concatenate(labels)


def train(policy, data, labels, epochs, batch, lr, rng):
    opt = torch.optim.Adam(policy.parameters(), lr=lr)
    loss_fn = nn.CrossEntropyLoss()
    n = len(labels)
    t = {k: torch.from_numpy(v) for k, v in data.items()}
    y = torch.from_numpy(labels)
    for _ in range(epochs):
        order = torch.from_numpy(rng.permutation(n))
        for i in range(0, n, batch):
            idx = order[i : i + batch]
            logits = policy(t["maps"][idx], t["local"][idx], t["state"][idx], t["feasible"][idx])
            loss = loss_fn(logits, y[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    return float(loss)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, default=Path("dagger_mcts.pt"), help="TorchScript file to write")
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=6, help="DAgger rounds after the first (expert) one")
    parser.add_argument("--steps", type=int, default=256, help="batch steps gathered per round")
    parser.add_argument("--beta", type=float, default=0.5, help="round i follows the expert with probability beta**i")
    parser.add_argument("--epochs", type=int, default=4, help="passes over the aggregated data per round")
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    envs = wtln.ExploreVectorEnv(num_envs=args.envs, threads=args.threads, action="grid")
    grid = int(round(np.sqrt(envs.single_action_space.n)))
    half = float(envs._batch.half_extent)
    side = np.linspace(-half, half, grid)
    points = np.stack(np.meshgrid(side, side, indexing="xy"), axis=-1).reshape(-1, 2)
    policy = GridPolicy(envs.single_observation_space["maps"].shape[0], grid * grid)

    obs, _ = envs.reset(seed=args.seed)
    data, labels = None, None
    started = time.perf_counter()
    total = (args.rounds + 1) * args.steps * args.envs
    with tqdm(total=total, unit="step", desc="DAgger") as bar:
        for r in range(args.rounds + 1):
            bar.set_postfix(round=r)
            obs, d, y = collect(envs, policy, obs, args.steps, args.beta**r, points, rng, bar)
            data = d if data is None else {k: np.concatenate([data[k], d[k]]) for k in d}
            labels = y if labels is None else np.concatenate([labels, y])
            loss = train(policy, data, labels, args.epochs, args.batch, args.lr, rng)
            bar.set_postfix(round=r, labels=len(labels), loss=f"{loss:.3f}")
    policy.eval()
    module = torch.jit.script(Exported(policy, grid, half))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    module.save(str(args.out))
    print(f"{len(labels)} MCTS labels, {time.perf_counter() - started:.0f} s; wrote {args.out}")
    print("Evaluate it beside the paper's planners:")
    print(f"  cargo run --release -- table --planners mcts,greedy,random,mine={args.out.resolve()} --out /tmp/mine")


if __name__ == "__main__":
    main()
