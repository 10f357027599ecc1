"""RLlib's PPO on the exploration task, with two env runners in worker
processes that never imported `wtln` themselves.

    pip install "ray[rllib]"
    python python/examples/rllib_ppo.py --iterations 3

The environment id is written `wtln:wtln/Explore-v0`, so that gymnasium
imports `wtln` (which registers the id) in whichever process makes the
environment; the unit action (`action="unit"`, a Box [-1, 1]²) is what
RLlib's Gaussian policy assumes, and `FlattenObservations` turns the Dict
observation into one vector for RLlib's default MLP. The printed returns
are RLlib's means over the episodes that ended in each iteration.
"""

from __future__ import annotations

import argparse
import time

import ray
from ray.rllib.algorithms.ppo import PPOConfig
from ray.rllib.connectors.env_to_module import FlattenObservations


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--env-runners", type=int, default=2)
    args = parser.parse_args()

    # The driver (with its local learner) and each env runner ask Ray for a
    # CPU; on a two-core machine that is more than Ray would count.
    ray.init(num_cpus=args.env_runners + 1, include_dashboard=False)
    config = (
        PPOConfig()
        .environment("wtln:wtln/Explore-v0", env_config={"action": "unit"})
        .env_runners(
            num_env_runners=args.env_runners,
            env_to_module_connector=lambda *_, **__: FlattenObservations(),
        )
        .training(train_batch_size_per_learner=1024, minibatch_size=256, num_epochs=2, lr=3e-4)
    )
    algo = config.build_algo()
    for i in range(args.iterations):
        started = time.perf_counter()
        result = algo.train()
        runners = result["env_runners"]
        print(
            f"iteration {i + 1}: episode return mean {runners.get('episode_return_mean', float('nan')):.2f}, "
            f"episodes {runners.get('num_episodes', 0)}, "
            f"env steps {runners.get('num_env_steps_sampled_lifetime', 0)}, "
            f"{time.perf_counter() - started:.1f} s"
        )
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
