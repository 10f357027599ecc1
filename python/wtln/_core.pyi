"""Type stub of the Rust extension ``wtln._core`` (python/src/lib.rs): the
batch of exploration environments that ``wtln.envs`` wraps. Not a public
API of its own: use ``wtln.ExploreEnv``, ``wtln.ExploreVectorEnv`` and
``wtln.parallel_env``. With ``robots`` > 1 every environment has one agent
per robot: observations, actions and advice are per agent (agent i·R + r is
robot r of environment i), rewards and endings per environment."""

from os import PathLike
from typing import Sequence

import numpy as np
import numpy.typing as npt

__version__: str

#: (maps (C, H, W), local (H, W), state features, feasible points (0 without a grid), action half extent m)
_Sizes = tuple[tuple[int, int, int], tuple[int, int], int, int, float]
#: The observation arrays the core writes into: maps, local, state, feasible.
_Buffers = tuple[
    npt.NDArray[np.float32],
    npt.NDArray[np.float32],
    npt.NDArray[np.float32],
    npt.NDArray[np.float32],
]

class VecCore:
    """``num_envs`` environments of ``robots`` robots each, stepped together on
    ``threads`` threads, the GIL released."""

    def __init__(
        self,
        num_envs: int,
        threads: int,
        scenario: str | PathLike[str] | None,
        planners_dir: str | PathLike[str] | None,
        obstacles: Sequence[int] | None,
        map_seed: int,
        map_count: int,
        action: str,
        grid_points_per_side: int,
        map_frame: str,
        obstacle_map: bool,
        planner_name: str,
        record_frames: bool,
        robots: int = 1,
        map_file: str | PathLike[str] | None = None,
        comms: str | None = None,
    ) -> None: ...
    def sizes(self) -> _Sizes: ...
    def poses(self) -> npt.NDArray[np.float64]:
        """Every agent's pose, (agents, 3): x, y (m, world frame), heading (rad)."""
        ...
    def teammate_poses(self, env: int, robot: int) -> npt.NDArray[np.float64]:
        """Robot ``robot``'s teammates in environment ``env`` as it knows them, (R - 1, 3)."""
        ...
    def reset(
        self, env: int, seed: int | None = None, obstacles: int | None = None, map: int | None = None
    ) -> None: ...
    def observe(self, buffers: _Buffers) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.int64] | npt.NDArray[np.float64],
        rewards: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        truncated: npt.NDArray[np.bool_],
        buffers: _Buffers,
    ) -> tuple[list[tuple[int, str]], list[int]]:
        """Steps every environment; returns (index, episodes.csv row as JSON) of
        those that ended and the indices that were reset."""
        ...
    def expert(self, name: str) -> npt.NDArray[np.float64]: ...
    def render(self, env: int) -> npt.NDArray[np.uint8]:
        """Environment ``env`` as an (H, W, 3) frame (needs ``record_frames``)."""
        ...
    def replay(self, actions: npt.NDArray[np.int64] | npt.NDArray[np.float64]) -> float: ...
