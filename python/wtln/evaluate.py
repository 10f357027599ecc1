"""Any Python policy as a row of ``wtln table``: run it on exactly the
table's maps, time every call, and write the rows the table reports beside
its own planners (``wtln table --include DIR``)."""

from __future__ import annotations

import csv
import json
import re
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from wtln.envs import ExploreVectorEnv

#: Map seed of the table's maps (the paper's scenario, ``scenarios/paper.toml``).
TABLE_MAP_SEED = 2022
#: Maps per obstacle count of the table.
TABLE_MAPS_PER_COUNT = 100
#: Obstacle counts of the table.
TABLE_OBSTACLE_COUNTS = (1, 2, 3)

Policy = Callable[..., Any]


def evaluate(
    policy: Policy,
    *,
    name: str,
    out: str | Path,
    maps: int = TABLE_MAPS_PER_COUNT,
    obstacles: Sequence[int] = TABLE_OBSTACLE_COUNTS,
    map_seed: int = TABLE_MAP_SEED,
    num_envs: int = 8,
    recurrent: bool = False,
    envs: ExploreVectorEnv | None = None,
    **options: Any,
) -> Path:
    """Runs ``policy`` once on map k of obstacle count n for every n in
    ``obstacles`` and k < ``maps`` (the table's maps with the defaults) and
    writes ``out/episodes.csv``: one row per episode, planner ``name``, the
    columns of the table's ``episodes.csv``. ``wtln table --include out``
    then reports it beside the table's planners, paired on the same maps.

    ``policy(observations)`` gets the batched observation dict of
    ``num_envs`` environments and returns their actions (as
    ``ExploreVectorEnv.step`` takes them); with ``recurrent=True`` it is
    called as ``policy(observations, episode_starts)``, ``episode_starts``
    a (num_envs,) bool array that is True where an environment's episode
    has just begun (reset the recurrent state there). Environments with no
    episode left still get actions, which are ignored.

    The runtime columns are measured in Python: each batched call's wall
    time, shared equally among the environments that still run an episode
    of the evaluation, so a call of the table's runtime column is one
    environment's share. ``options`` are those of ``ExploreVectorEnv``
    (e.g. ``action="grid"``); pass ``envs`` to use an environment of your
    own instead (it must draw the table's maps: ``map_seed``). Returns ``out``.
    """
    if not re.fullmatch(r"[A-Za-z0-9_-]+", name):
        raise ValueError(f"name must be letters, digits, `_` or `-` (it names a table row), got {name!r}")
    if maps < 1 or not obstacles:
        raise ValueError("evaluate needs at least one map and one obstacle count")
    jobs = [(int(n), k) for n in obstacles for k in range(maps)]
    if envs is None:
        envs = ExploreVectorEnv(
            num_envs=min(num_envs, len(jobs)), map_seed=map_seed, planner_name=name, **options
        )
    n_envs = envs.num_envs
    running: list[tuple[int, int] | None] = [None] * n_envs
    first = jobs[:n_envs]
    running[: len(first)] = first
    obs, _ = envs.reset(options={"maps": first + [None] * (n_envs - len(first))})
    upcoming = iter(jobs[n_envs:])
    call_shares: list[list[float]] = [[] for _ in range(n_envs)]
    starts = np.ones(n_envs, dtype=np.bool_)
    rows: list[dict[str, Any]] = []
    began = time.perf_counter()
    while any(job is not None for job in running):
        t0 = time.perf_counter()
        actions = policy(obs, starts.copy()) if recurrent else policy(obs)
        share = (time.perf_counter() - t0) / sum(job is not None for job in running)
        for i, job in enumerate(running):
            if job is not None:
                call_shares[i].append(share)
        obs, _, terminated, truncated, infos = envs.step(actions)
        starts[:] = False
        reset_any = False
        for i in np.flatnonzero(terminated | truncated):
            if running[i] is None:
                continue
            # The vector env's info holds each field as an array over the environments.
            # (keys with a leading `_` are gymnasium's masks of which hold a value).
            row = {k: _python(v[i]) for k, v in infos["episode"].items() if not k.startswith("_")}
            if (row["obstacles"], row["map"]) != running[i]:
                raise RuntimeError(f"environment {i} ran {row['obstacles']}/{row['map']}, expected {running[i]}")
            row["planner"] = name
            row["runtime_mean_s"] = float(np.mean(call_shares[i]))
            row["runtime_max_s"] = float(np.max(call_shares[i]))
            rows.append(row)
            call_shares[i] = []
            running[i] = next(upcoming, None)
            if running[i] is not None:
                envs.reset_one(i, *running[i])
                starts[i] = True
                reset_any = True
        if reset_any:
            obs = envs.observation()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    _write_rows(out / "episodes.csv", sorted(rows, key=lambda r: (r["obstacles"], r["map"])))
    (out / "evaluation.json").write_text(
        json.dumps(
            {
                "planner": name,
                "map_seed": map_seed,
                "maps": maps,
                "obstacles": [int(n) for n in obstacles],
                "num_envs": n_envs,
                "recurrent": recurrent,
                "options": {k: str(v) for k, v in options.items()},
                "wall_s": time.perf_counter() - began,
            },
            indent=2,
        )
        + "\n"
    )
    return out


def _python(v: Any) -> Any:
    return v.item() if isinstance(v, np.generic) else v


def _write_rows(path: Path, rows: list[dict[str, Any]]) -> None:
    """The rows as ``episodes.csv`` writes them: the record's fields in
    order, an empty cell for a missing value, booleans as true/false."""

    def cell(v: Any) -> str:
        if v is None:
            return ""
        if isinstance(v, bool):
            return "true" if v else "false"
        return repr(v) if isinstance(v, float) else str(v)

    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(list(rows[0].keys()))
        for r in rows:
            w.writerow([cell(v) for v in r.values()])
