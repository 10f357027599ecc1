"""Following a built-in planner's advice step by step in the Python
environment repeats `wtln episode` on the same map exactly."""

import json

import pytest

import wtln

from conftest import REPO, run


@pytest.mark.parametrize("planner, obstacles, index", [("greedy", 1, 0), ("greedy", 3, 4), ("mcts", 2, 1)])
def test_expert_driven_env_repeats_wtln_episode(wtln_bin, planner, obstacles, index):
    cli = run(
        [wtln_bin, "episode", "--planner", planner, "--obstacles", str(obstacles), "--map", str(index), "--json"],
        cwd=REPO,
    )
    assert cli.returncode == 0, cli.stderr
    want = json.loads(cli.stdout)

    # The table's maps: the paper scenario's seed.
    env = wtln.ExploreEnv(map_seed=2022, planners_dir=REPO / "planners")
    env.reset(options={"obstacles": obstacles, "map": index})
    total, steps = 0.0, 0
    while True:
        _, reward, terminated, truncated, info = env.step(env.expert(planner))
        total += reward
        steps += 1
        if terminated or truncated:
            break
    got = info["episode"]
    assert got["map_hash"] == want["map_hash"]
    for field in ("reward", "policy_steps", "success", "failure", "completion_time_s", "sim_time_s"):
        assert got[field] == want[field], field
    assert total == pytest.approx(want["reward"], abs=1e-9)
    assert steps == want["policy_steps"]
