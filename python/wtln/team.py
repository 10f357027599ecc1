"""Teams of robots as a PettingZoo ``ParallelEnv``; the stepping is Rust (`wtln._core`).

``wtln.parallel_env(robots=3)`` makes one environment in which every robot
of the team is an agent (``robot_0`` … ``robot_{R-1}``). The robots share
one belief (or, with ``comms="range_m=5:line_of_sight=true"`` or any other
radio channel, each keeps its own and they talk over the channel); each has its own MPC, which keeps it clear of the obstacles and
of its teammates. It is the same core as ``wtln/Explore-v0``: a team of one
is that environment. See ``docs/teams.md`` and ``docs/python.md``.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from wtln.envs import RENDER_FPS, _RENDER_MODES, _actions, _Batch, _core, _record, _render_mode

#: The most robots a team may have (`MAX_ROBOTS` of the Rust crate).
MAX_ROBOTS = 8


def parallel_env(robots: int = 2, render_mode: str | None = None, **options: Any) -> "ExploreParallelEnv":
    """A team of ``robots`` exploring one map at a time; ``options`` are
    those of ``wtln/Explore-v0`` (``action``, ``obstacles``, ``map_seed``,
    ``map``: a map file, e.g. a ROS ``map_server`` YAML; ``comms``: a radio
    channel, ``"radio"`` or ``"KEY=VALUE:…"`` of ``[team.comms]``, …)."""
    return ExploreParallelEnv(robots=robots, render_mode=render_mode, **options)


class ExploreParallelEnv(ParallelEnv):
    """A team of robots exploring one random map at a time, every robot an agent.

    Each step is one policy step (0.5 s) for the whole team: every agent's
    action is its robot's reference displacement (as in ``wtln/Explore-v0``:
    ``action="delta"``, ``"unit"`` or ``"grid"``); the robots' MPCs drive
    them there in a fixed order from each other's previous plans, every
    robot measures, and the one belief is updated with the union of their
    views. Every agent gets the team's reward (the normalised mutual
    information of that union). The episode terminates for every agent on
    the coverage goal or when any robot touches an obstacle, a wall or a
    teammate, and is truncated at the timeout; then ``agents`` is empty and
    every agent's ``infos[agent]["episode"]`` holds the episode's row of
    ``episodes.csv``.

    An agent's observation is the single-robot policy's, from its own pose
    on the shared belief (``maps``, ``local``, ``state`` and, for grid
    actions, ``feasible``), plus ``teammates``: one row per other robot in
    team order, its position relative to this robot (x, y in m, world
    frame) and its heading (rad). Under a radio channel (``comms``) the
    maps are the robot's own belief and ``teammates`` what their latest
    beacons said, so that decentralised policies can be trained; the
    reward is the team's, on everything the team measured.
    """

    metadata = {
        "name": "wtln_explore_team_v0",
        "render_modes": _RENDER_MODES,
        "render_fps": RENDER_FPS,
        "is_parallelizable": True,
    }

    def __init__(self, robots: int = 2, render_mode: str | None = None, **options: Any):
        super().__init__()
        if not isinstance(robots, (int, np.integer)) or not 1 <= robots <= MAX_ROBOTS:
            raise ValueError(f"robots must be an integer from 1 to {MAX_ROBOTS}, got {robots!r}")
        robots = int(robots)
        self.render_mode = _render_mode(render_mode)
        threads = options.pop("threads", 1)
        self._core = _core(1, threads, options, record_frames=self.render_mode is not None, robots=robots)
        self._batch = _Batch(self._core, 1, options.get("action") == "unit", num_agents=robots)
        self.possible_agents = [f"robot_{i}" for i in range(robots)]
        self.agents: list[str] = []
        single, action = self._batch.single_spaces()
        teammates = spaces.Box(-np.inf, np.inf, (robots - 1, 3), np.float32)
        self._observation_space = spaces.Dict({**single.spaces, "teammates": teammates})
        self._action_space = action

    def observation_space(self, agent: str) -> spaces.Space:
        return self._observation_space

    def action_space(self, agent: str) -> spaces.Space:
        return self._action_space

    @property
    def half_extent_m(self) -> float:
        """Half the side of the action square, m: δ = unit action × this."""
        return self._batch.half_extent

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        options = dict(options or {})
        self._core.reset(0, seed, options.pop("obstacles", None), options.pop("map", None))
        if options:
            # PettingZoo's conformance test passes options of its own, so
            # unknown ones are not an error here, only worth a warning.
            warnings.warn(
                f"ignored reset option(s) {', '.join(sorted(options))}; known: obstacles, map", stacklevel=2
            )
        self.agents = list(self.possible_agents)
        self._core.observe(self._batch.buffers())
        return self._observations(), {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]):
        if not self.agents:
            raise RuntimeError("the episode has ended (or never started): call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions: no action for {', '.join(missing)}")
        b = self._batch
        stacked = [actions[a] for a in self.possible_agents]
        ended, _ = self._core.step(
            _actions(b, stacked, len(stacked)), b.rewards, b.terminated, b.truncated, b.buffers()
        )
        agents = self.agents
        reward, terminated, truncated = float(b.rewards[0]), bool(b.terminated[0]), bool(b.truncated[0])
        infos: dict[str, dict[str, Any]] = {a: {} for a in agents}
        if ended:
            record = _record(ended[0][1])
            for a in agents:
                infos[a]["episode"] = record
            self.agents = []
        return (
            self._observations(),
            {a: reward for a in agents},
            {a: terminated for a in agents},
            {a: truncated for a in agents},
            infos,
        )

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        # Every robot stays until the team's episode ends, for all at once.
        poses = self._core.poses()
        out = {}
        for i, agent in enumerate(self.possible_agents):
            obs = self._batch.observation(copy=True, index=i)
            # What robot i knows of the others: under a radio channel, their latest beacons.
            others = self._core.teammate_poses(0, i)
            others[:, :2] -= poses[i, :2]
            obs["teammates"] = others.astype(np.float32)
            out[agent] = obs
        return out

    def action_masks(self) -> dict[str, np.ndarray]:
        """Each agent's feasible points of the action grid now, (G²,) bool (``action="grid"`` only)."""
        masks = self._batch.action_masks()
        return {a: masks[i].copy() for i, a in enumerate(self.possible_agents)}

    def expert(self, name: str) -> dict[str, np.ndarray]:
        """Each agent's δ (m, world frame) from the built-in planner ``name``,
        every robot with its own planner, advised in team order as ``wtln``
        runs a team, so following it repeats ``wtln episode --robots R``."""
        deltas = self._core.expert(name)
        return {a: deltas[i] for i, a in enumerate(self.possible_agents)}

    def render(self) -> np.ndarray | None:
        """With ``render_mode="rgb_array"``, the team now as an (H, W, 3)
        uint8 frame (every robot in its own colour); else None."""
        if self.render_mode is None:
            return None
        return self._core.render(0)

    def state(self) -> np.ndarray:
        """Every robot's pose, (R, 3) float32: x, y (m, world frame), heading (rad)."""
        return self._core.poses().astype(np.float32)

    def close(self) -> None:
        pass
