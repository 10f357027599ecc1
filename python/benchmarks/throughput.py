"""Policy steps per second of the vector environment from Python, beside the
same environments and actions stepped from Rust in the same run.

    python python/benchmarks/throughput.py --envs 8 --threads 2 --steps 400

Random feasible grid actions (uniform over each environment's feasible
points) are drawn in Python; the run is then repeated from the same seeds
with the recorded actions by `rust_replay`, which steps and observes in
Rust without returning to Python. The two runs do the same work: the same
maps, trajectories and observations. Rounds alternate Python and Rust so
that the machine's drift hits both.
"""

import argparse
import time

import numpy as np

import wtln


def python_run(envs, steps, seed, rng):
    feasible = envs.reset(seed=seed)[0]["feasible"]
    actions = np.empty((steps, envs.num_envs), dtype=np.int64)
    started = time.perf_counter()
    for t in range(steps):
        a = np.array([rng.choice(np.flatnonzero(f)) for f in feasible], dtype=np.int64)
        actions[t] = a
        obs, *_ = envs.step(a)
        feasible = obs["feasible"]
    return time.perf_counter() - started, actions


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", type=int, default=8)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=400, help="batch steps per round")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    envs = wtln.ExploreVectorEnv(num_envs=args.envs, threads=args.threads, action="grid")
    policy_steps = args.envs * args.steps
    py_rates, rust_rates = [], []
    for r in range(args.rounds):
        seed = args.seed + 1000 * r
        py_s, actions = python_run(envs, args.steps, seed, np.random.default_rng(seed))
        envs.reset(seed=seed)
        rust_s = envs.rust_replay(actions)
        py_rates.append(policy_steps / py_s)
        rust_rates.append(policy_steps / rust_s)
        print(
            f"round {r + 1}: python {py_rates[-1]:7.0f} policy steps/s, rust {rust_rates[-1]:7.0f}, "
            f"ratio {py_rates[-1] / rust_rates[-1]:.3f}"
        )
    py, rust = np.median(py_rates), np.median(rust_rates)
    print(
        f"median of {args.rounds} rounds, {args.envs} environments, {args.threads} threads, "
        f"{policy_steps} policy steps a round: python {py:.0f} policy steps/s, rust {rust:.0f}, ratio {py / rust:.3f}"
    )


if __name__ == "__main__":
    main()
