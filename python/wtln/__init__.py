"""Where to Look Next (Lodel et al., ICRA 2022) as gymnasium environments.

Importing the package registers ``wtln/Explore-v0``; ``wtln.parallel_env(robots=N)``
makes a team of N robots as a PettingZoo ``ParallelEnv``::

    import gymnasium as gym
    import wtln  # noqa: F401  (registers the environments)

    env = gym.make("wtln/Explore-v0")
    envs = gym.make_vec("wtln/Explore-v0", num_envs=8, vectorization_mode="vector_entry_point")

The environments step in Rust (the same code as ``wtln train``); see
``docs/python.md`` in the repository for the options, spaces and experts.
"""

import gymnasium

from wtln._core import __version__
from wtln.envs import TRAINING_MAP_SEED, TRAINING_MAPS_PER_COUNT, ExploreEnv, ExploreVectorEnv
from wtln.evaluate import TABLE_MAP_SEED, TABLE_MAPS_PER_COUNT, TABLE_OBSTACLE_COUNTS, evaluate
from wtln.team import ExploreParallelEnv, parallel_env

__all__ = [
    "ExploreEnv",
    "ExploreParallelEnv",
    "ExploreVectorEnv",
    "TABLE_MAP_SEED",
    "TABLE_MAPS_PER_COUNT",
    "TABLE_OBSTACLE_COUNTS",
    "evaluate",
    "parallel_env",
    "TRAINING_MAP_SEED",
    "TRAINING_MAPS_PER_COUNT",
    "__version__",
]

ENV_ID = "wtln/Explore-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="wtln.envs:ExploreEnv",
        vector_entry_point="wtln.envs:ExploreVectorEnv",
        # The episode truncates itself at t_max (128 s = 256 policy steps).
        max_episode_steps=None,
    )
