"""``wtln.evaluate``: a Python policy on the table's maps, as rows that
``wtln table --include`` reports beside its own planners."""

import csv
import subprocess

import numpy as np
import pytest

import wtln

WALL_TIME = {"runtime_mean_s", "runtime_max_s", "mpc_mean_s"}


def rows(path, drop=WALL_TIME | {"planner"}):
    def value(v):
        try:
            return float(v)
        except ValueError:
            return v

    with open(path) as f:
        return [{k: value(v) for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_the_mcts_expert_as_a_python_policy_is_the_mcts_row(tmp_path, wtln_bin):
    table = tmp_path / "table"
    sweep = ["--maps", "2", "--obstacles", "1,2"]
    subprocess.run([wtln_bin, "table", *sweep, "--planners", "mcts", "--out", table], check=True, capture_output=True)
    # Three environments for four episodes: one starts its second map mid-run.
    envs = wtln.ExploreVectorEnv(num_envs=3, map_seed=wtln.TABLE_MAP_SEED)
    out = wtln.evaluate(
        lambda obs: envs.expert("mcts"), name="mcts_py", out=tmp_path / "py", maps=2, obstacles=(1, 2), envs=envs
    )
    assert rows(out / "episodes.csv") == rows(table / "episodes.csv")
    timed = rows(out / "episodes.csv", drop=set())
    assert all(r["planner"] == "mcts_py" and r["runtime_mean_s"] > 0 for r in timed)

    report = tmp_path / "report"
    subprocess.run(
        [wtln_bin, "table", *sweep, "--planners", "mcts,greedy", "--include", out, "--out", report],
        check=True,
        capture_output=True,
    )
    text = (report / "table.md").read_text()
    assert "| mcts_py † |" in text, text
    assert "| mcts_py | +0.00 ± 0.00 | +0.00 ± 0.00 |" in text, "paired with mcts on the same maps"
    assert (report / "plots" / "compute.png").exists()


def test_a_recurrent_policy_sees_each_episode_start_and_bad_input_is_refused(tmp_path, wtln_bin):
    seen = []

    def policy(obs, starts):
        seen.append(starts)
        return np.zeros((len(starts), 2))

    out = wtln.evaluate(
        policy, name="still", out=tmp_path / "still", maps=3, obstacles=(1,), num_envs=2, recurrent=True,
        scenario=None,
    )
    assert seen[0].all(), "every environment starts an episode at the first call"
    assert sum(s.sum() for s in seen) == 3, "one start per episode"
    assert len(rows(out / "episodes.csv")) == 3
    with pytest.raises(ValueError, match="name"):
        wtln.evaluate(policy, name="a b", out=tmp_path / "x")

    # Rows of other maps are refused by the table, naming the file.
    other = tmp_path / "other"
    wtln.evaluate(lambda o: np.zeros((1, 2)), name="elsewhere", out=other, maps=1, obstacles=(1,), num_envs=1,
                  map_seed=7)
    run = subprocess.run(
        [wtln_bin, "table", "--maps", "1", "--obstacles", "1", "--planners", "greedy", "--include", other,
         "--out", tmp_path / "t"],
        capture_output=True, text=True,
    )
    assert run.returncode != 0 and "map hash" in run.stderr and "episodes.csv" in run.stderr, run.stderr
