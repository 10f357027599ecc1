"""The gymnasium classes of the exploration task; the stepping is Rust (`wtln._core`)."""

from __future__ import annotations

import json
import os
from typing import Any, Iterable, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from wtln._core import VecCore

#: Seed of the training maps (`train_map_seed` of the shipped recipes); the
#: table's maps use the scenario seed (2022 for the paper's scenario).
TRAINING_MAP_SEED = 7001
#: Maps per obstacle count the training recipes draw from.
TRAINING_MAPS_PER_COUNT = 200

_OPTION_NAMES = (
    "map",
    "comms",
    "scenario",
    "planners_dir",
    "obstacles",
    "map_seed",
    "map_count",
    "threads",
    "action",
    "grid_points_per_side",
    "map_frame",
    "obstacle_map",
    "context_cells",
    "frontier_path",
    "planner_name",
)


#: The kinds of action: δ in metres (the paper's), δ scaled to [−1, 1]² (for
#: learners that assume a unit Box), or a point of the action grid.
_ACTIONS = ("delta", "unit", "grid")


#: Frames per second of a rendered episode: one frame per policy step (0.5 s).
RENDER_FPS = 2
_RENDER_MODES = ["rgb_array"]


def _render_mode(render_mode: str | None) -> str | None:
    if render_mode is not None and render_mode not in _RENDER_MODES:
        raise ValueError(f"render_mode must be one of {_RENDER_MODES} or None, got {render_mode!r}")
    return render_mode


def _core(
    num_envs: int, threads: int | None, options: dict[str, Any], record_frames: bool = False, robots: int = 1
) -> VecCore:
    unknown = sorted(set(options) - set(_OPTION_NAMES))
    if unknown:
        raise TypeError(
            f"unknown option(s) {', '.join(unknown)}; known options: {', '.join(_OPTION_NAMES)}"
        )
    if not isinstance(num_envs, int) or num_envs < 1:
        raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
    if threads is None:
        threads = max(1, min(num_envs, os.cpu_count() or 1))
    obstacles = options.get("obstacles")
    if isinstance(obstacles, int):
        obstacles = [obstacles]
    scenario = options.get("scenario")
    planners_dir = options.get("planners_dir")
    action = str(options.get("action", "delta"))
    if action not in _ACTIONS:
        raise ValueError(f"action must be one of {', '.join(_ACTIONS)}, got {action!r}")
    return VecCore(
        num_envs,
        threads,
        None if scenario is None else os.fspath(scenario),
        None if planners_dir is None else os.fspath(planners_dir),
        None if obstacles is None else [int(n) for n in obstacles],
        int(options.get("map_seed", TRAINING_MAP_SEED)),
        int(options.get("map_count", TRAINING_MAPS_PER_COUNT)),
        # The core steps δ in metres; `unit` actions are scaled in `_actions`.
        "delta" if action == "unit" else action,
        int(options.get("grid_points_per_side", 17)),
        str(options.get("map_frame", "world")),
        bool(options.get("obstacle_map", False)),
        str(options.get("planner_name", "python")),
        record_frames,
        robots,
        None if options.get("map") is None else os.fspath(options["map"]),
        None if options.get("comms") is None else str(options["comms"]),
        None if options.get("context_cells") is None else int(options["context_cells"]),
        bool(options.get("frontier_path", False)),
    )


class _Batch:
    """The observation and step arrays of a core, allocated once: one
    observation per agent (``num_agents``, the robots of every environment)
    and one reward and ending per environment."""

    def __init__(self, core: VecCore, num_envs: int, unit_actions: bool, num_agents: int | None = None):
        maps, local, state, feasible, half_extent = core.sizes()
        agents = num_envs if num_agents is None else num_agents
        self.half_extent = half_extent
        self.unit_actions = unit_actions
        self.grid_points = feasible
        self.maps = np.zeros((agents, *maps), dtype=np.float32)
        self.local = np.zeros((agents, 1, *local), dtype=np.float32)
        self.state = np.zeros((agents, state), dtype=np.float32)
        self.feasible = np.zeros((agents, feasible), dtype=np.float32)
        self.rewards = np.zeros(num_envs, dtype=np.float64)
        self.terminated = np.zeros(num_envs, dtype=np.bool_)
        self.truncated = np.zeros(num_envs, dtype=np.bool_)

    def buffers(self):
        return (self.maps, self.local, self.state, self.feasible)

    def observation(self, copy: bool, index: slice | int = slice(None)) -> dict[str, np.ndarray]:
        obs = {"maps": self.maps[index], "local": self.local[index], "state": self.state[index]}
        if self.grid_points:
            obs["feasible"] = self.feasible[index]
        return {k: v.copy() for k, v in obs.items()} if copy else obs

    def single_spaces(self) -> tuple[spaces.Dict, spaces.Space]:
        obs = {
            "maps": spaces.Box(0.0, 1.0, self.maps.shape[1:], np.float32),
            "local": spaces.Box(0.0, 1.0, self.local.shape[1:], np.float32),
            "state": spaces.Box(-1.0, 1.0, self.state.shape[1:], np.float32),
        }
        if self.grid_points:
            obs["feasible"] = spaces.Box(0.0, 1.0, (self.grid_points,), np.float32)
            action: spaces.Space = spaces.Discrete(self.grid_points)
        else:
            e = 1.0 if self.unit_actions else self.half_extent
            action = spaces.Box(-e, e, (2,), np.float32)
        return spaces.Dict(obs), action

    def action_masks(self) -> np.ndarray:
        """Which points of the action grid are feasible now: (num_envs, G²) bool."""
        if not self.grid_points:
            raise ValueError('action masks exist for action="grid" only; this environment has a Box action')
        return self.feasible > 0.5


def _actions(batch: _Batch, actions: Any, num_envs: int) -> np.ndarray:
    """The actions of ``num_envs`` agents as the core takes them."""
    if batch.grid_points:
        return np.ascontiguousarray(np.asarray(actions, dtype=np.int64).reshape(num_envs))
    delta = np.asarray(actions, dtype=np.float64).reshape(num_envs, 2)
    if batch.unit_actions:
        # The unit square onto the action square (the core clamps to it).
        delta = delta * batch.half_extent
    return np.ascontiguousarray(delta)


def _record(row_json: str) -> dict[str, Any]:
    return json.loads(row_json)


class ExploreEnv(gym.Env):
    """One robot exploring one random map at a time (Lodel et al., ICRA 2022).

    Each step is one policy step (0.5 s): the action is a reference
    displacement δ in metres (``action="delta"``, a Box over the ±4 m square),
    the same scaled to the Box [−1, 1]² (``action="unit"``, which SB3,
    CleanRL and RLlib assume), or a point of the 17 × 17 lattice over that
    square (``action="grid"``, with ``action_masks()`` for MaskablePPO);
    the shared MPC drives the robot there for five 0.1 s steps, the robot
    measures, and the reward is the normalised mutual information gained.
    The episode terminates on the coverage goal or a collision and is
    truncated at the timeout (128 s on the paper's maps). With ``map=PATH``
    (a ROS ``map_server`` YAML or a TOML map) every episode is on that map,
    a seeded draw of the starts and targets (``reset(options={"map": K})``
    picks draw K), under the buildings' settings unless ``scenario`` is given. At its end ``info["episode"]`` holds
    the same fields as a row of ``episodes.csv``. See ``docs/python.md``.
    """

    metadata = {"render_modes": _RENDER_MODES, "render_fps": RENDER_FPS}

    def __init__(self, render_mode: str | None = None, **options: Any):
        super().__init__()
        self.render_mode = _render_mode(render_mode)
        threads = options.pop("threads", 1)
        self._core = _core(1, threads, options, record_frames=self.render_mode is not None)
        self._batch = _Batch(self._core, 1, options.get("action") == "unit")
        self.observation_space, self.action_space = self._batch.single_spaces()
        self._needs_reset = True

    @property
    def half_extent_m(self) -> float:
        """Half the side of the action square, m: δ = unit action × this."""
        return self._batch.half_extent

    def action_masks(self) -> np.ndarray:
        """The feasible points of the action grid now, (G²,) bool: the
        convention of sb3-contrib's ``MaskablePPO`` (``action="grid"`` only)."""
        return self._batch.action_masks()[0].copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        self._core.reset(0, seed, options.pop("obstacles", None), options.pop("map", None))
        if options:
            raise ValueError(f"unknown reset option(s) {', '.join(sorted(options))}; known: obstacles, map")
        self._core.observe(self._batch.buffers())
        self._needs_reset = False
        return self._batch.observation(copy=True, index=0), {}

    def step(self, action: Any):
        if self._needs_reset:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        b = self._batch
        ended, _ = self._core.step(_actions(b, action, 1), b.rewards, b.terminated, b.truncated, b.buffers())
        info: dict[str, Any] = {}
        if ended:
            info["episode"] = _record(ended[0][1])
            self._needs_reset = True
        return (
            b.observation(copy=True, index=0),
            float(b.rewards[0]),
            bool(b.terminated[0]),
            bool(b.truncated[0]),
            info,
        )

    def expert(self, name: str) -> np.ndarray:
        """The δ (m, world frame) that the built-in planner ``name`` (``mcts``,
        ``greedy``, ``random``) recommends now."""
        return self._core.expert(name)[0]

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``, the episode now as an (H, W, 3)
        uint8 frame drawn like the episode GIFs of ``wtln table`` (belief,
        obstacles, path, viewpoints, reference, MPC plan, robot); else None."""
        if self.render_mode is None:
            return None
        return self._core.render(0)


class ExploreVectorEnv(VectorEnv):
    """``num_envs`` exploration environments stepped together in Rust, in
    parallel on ``threads`` threads with the GIL released.

    Autoreset is gymnasium's ``NEXT_STEP``: the step after an episode ends
    resets that environment (its action is ignored; reward 0). Observations
    are written into arrays allocated once; with ``copy=True`` (the default)
    each call returns copies, with ``copy=False`` the same arrays every step.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": _RENDER_MODES, "render_fps": RENDER_FPS}

    def __init__(self, num_envs: int = 1, copy: bool = True, render_mode: str | None = None, **options: Any):
        self.render_mode = _render_mode(render_mode)
        threads = options.pop("threads", None)
        self._core = _core(num_envs, threads, options, record_frames=self.render_mode is not None)
        self._batch = _Batch(self._core, num_envs, options.get("action") == "unit")
        self.num_envs = num_envs
        self.copy = copy
        self.single_observation_space, self.single_action_space = self._batch.single_spaces()
        self.observation_space = gym.vector.utils.batch_space(self.single_observation_space, num_envs)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)

    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict[str, Any] | None = None):
        seeds = self._seeds(seed)
        if seed is not None:
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seeds[0])
        maps = self._maps(dict(options or {}))
        for i, (s, m) in enumerate(zip(seeds, maps)):
            n, k = m if m is not None else (None, None)
            self._core.reset(i, s, n, k)
        self._core.observe(self._batch.buffers())
        return self._batch.observation(self.copy), {}

    def _seeds(self, seed: int | Sequence[int | None] | None) -> list[int | None]:
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)):
            return [int(seed) + i for i in range(self.num_envs)]
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: {len(seeds)} seeds for {self.num_envs} environments")
        return seeds

    def _maps(self, options: dict[str, Any]) -> list[tuple[int, int] | None]:
        maps: Iterable[tuple[int, int] | None]
        if "maps" in options:
            maps = [None if m is None else (int(m[0]), int(m[1])) for m in options.pop("maps")]
        elif "obstacles" in options or "map" in options:
            if "obstacles" not in options or "map" not in options:
                raise ValueError("options: give both `obstacles` and `map` to choose a map, or neither")
            maps = [(int(options.pop("obstacles")), int(options.pop("map")))] * self.num_envs
        else:
            maps = [None] * self.num_envs
        if options:
            raise ValueError(f"unknown reset option(s) {', '.join(sorted(options))}; known: obstacles, map, maps")
        maps = list(maps)
        if len(maps) != self.num_envs:
            raise ValueError(f"options: {len(maps)} maps for {self.num_envs} environments")
        return maps

    def step(self, actions: Any):
        b = self._batch
        ended, _ = self._core.step(
            _actions(b, actions, self.num_envs), b.rewards, b.terminated, b.truncated, b.buffers()
        )
        infos: dict[str, Any] = {}
        for i, row in ended:
            infos = self._add_info(infos, {"episode": _record(row)}, i)
        copy = self.copy
        return (
            b.observation(copy),
            b.rewards.copy() if copy else b.rewards,
            b.terminated.copy() if copy else b.terminated,
            b.truncated.copy() if copy else b.truncated,
            infos,
        )

    @property
    def half_extent_m(self) -> float:
        """Half the side of the action square, m: δ = unit action × this."""
        return self._batch.half_extent

    def action_masks(self) -> np.ndarray:
        """The feasible points of the action grid in every environment now,
        (num_envs, G²) bool (``action="grid"`` only)."""
        return self._batch.action_masks().copy()

    def expert(self, name: str) -> np.ndarray:
        """For every environment, the δ (m, world frame) that the built-in
        planner ``name`` (``mcts``, ``greedy``, ``random``) recommends in its
        current state: a ``(num_envs, 2)`` float64 array, the labels for
        behaviour cloning and DAgger. Each environment keeps its own expert,
        reset with the seed ``wtln`` gives that planner on the map, so
        following its advice at every step repeats ``wtln episode``."""
        return self._core.expert(name)

    def reset_one(self, index: int, obstacles: int, map: int) -> None:
        """Starts environment ``index`` on map ``map`` of count ``obstacles``
        now, not at its next step; read the observation with ``observation()``."""
        self._core.reset(index, None, obstacles, map)

    def observation(self) -> dict[str, np.ndarray]:
        """Every environment's observation now (after ``reset_one``)."""
        self._core.observe(self._batch.buffers())
        return self._batch.observation(self.copy)

    def render(self) -> tuple[np.ndarray, ...] | None:
        """With ``render_mode="rgb_array"``, one (H, W, 3) uint8 frame per
        environment (gymnasium 1.x's vector convention); else None."""
        if self.render_mode is None:
            return None
        return tuple(self._core.render(i) for i in range(self.num_envs))

    def call(self, name: str, *args: Any, **kwargs: Any) -> Any:
        """Calls method ``name`` (e.g. ``call("expert", "mcts")``), or reads an attribute."""
        attr = getattr(self, name)
        return attr(*args, **kwargs) if callable(attr) else attr

    def rust_replay(self, actions: np.ndarray) -> float:
        """Steps the batch through ``actions`` ((T, N) grid indices or (T, N, 2)
        δ) entirely in Rust, observations included; returns the seconds it took."""
        return self._core.replay(actions)
