"""The team as a PettingZoo ParallelEnv: the conformance test, parity with
`wtln episode --robots R`, and a team of one being `wtln/Explore-v0`."""

import json
import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import wtln

from conftest import REPO, run


@pytest.mark.parametrize("action", ["delta", "grid"])
def test_the_team_passes_pettingzoos_parallel_api_test(action):
    env = wtln.parallel_env(robots=3, action=action)
    with warnings.catch_warnings():
        # The test resets with options of its own, which the env ignores with a warning.
        warnings.simplefilter("ignore", UserWarning)
        parallel_api_test(env, num_cycles=300)


@pytest.mark.parametrize(
    "planner, robots, obstacles, index",
    [("greedy", 3, 2, 1), ("frontier", 2, 3, 0), ("mcts", 3, 1, 2), ("dec_mcts", 3, 2, 1)],
)
def test_following_the_team_expert_repeats_wtln_episode(wtln_bin, planner, robots, obstacles, index):
    cli = run(
        [wtln_bin, "episode", "--planner", planner, "--robots", str(robots),
         "--obstacles", str(obstacles), "--map", str(index), "--json"],
        cwd=REPO,
    )
    assert cli.returncode == 0, cli.stderr
    want = json.loads(cli.stdout)
    env = wtln.parallel_env(robots=robots, map_seed=2022, planners_dir=REPO / "planners")
    env.reset(options={"obstacles": obstacles, "map": index})
    total, steps = 0.0, 0
    while env.agents:
        _, rewards, _, _, infos = env.step(env.expert(planner))
        assert len(set(rewards.values())) == 1, "every agent gets the team's reward"
        total += rewards["robot_0"]
        steps += 1
    got = infos["robot_0"]["episode"]
    assert got["robots"] == robots and got["map_hash"] == want["map_hash"]
    for field in ("reward", "policy_steps", "success", "failure", "completion_time_s", "min_robot_clearance_m"):
        assert got[field] == want[field], field
    assert total == pytest.approx(want["reward"], abs=1e-9)
    assert steps == want["policy_steps"]


def test_a_team_of_one_is_the_single_robot_env():
    team = wtln.parallel_env(robots=1, map_seed=2022)
    single = wtln.ExploreEnv(map_seed=2022)
    obs_team, _ = team.reset(options={"obstacles": 2, "map": 3})
    obs_single, _ = single.reset(options={"obstacles": 2, "map": 3})
    rng = np.random.default_rng(0)
    for _ in range(20):
        for key in obs_single:
            np.testing.assert_array_equal(obs_team["robot_0"][key], obs_single[key])
        assert obs_team["robot_0"]["teammates"].shape == (0, 3)
        delta = rng.uniform(-4.0, 4.0, 2)
        obs_team, rewards, terms, truncs, _ = team.step({"robot_0": delta})
        obs_single, reward, term, trunc, _ = single.step(delta)
        assert rewards["robot_0"] == reward and terms["robot_0"] == term and truncs["robot_0"] == trunc
        if term or trunc:
            break


def test_teammates_are_seen_relative_to_each_robot():
    env = wtln.parallel_env(robots=3, map_seed=2022)
    obs, _ = env.reset(options={"obstacles": 1, "map": 0})
    poses = env.state()
    for i, agent in enumerate(env.possible_agents):
        others = [j for j in range(3) if j != i]
        np.testing.assert_allclose(obs[agent]["teammates"][:, :2], poses[others, :2] - poses[i, :2], atol=1e-5)
        assert env.observation_space(agent).contains(obs[agent])


@pytest.mark.parametrize("robots", [0, 9, 2.5])
def test_a_team_size_out_of_range_is_refused(robots):
    with pytest.raises(ValueError, match="robots"):
        wtln.parallel_env(robots=robots)
