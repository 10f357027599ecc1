"""The team as a PettingZoo ParallelEnv: the conformance test, parity with
`wtln episode --robots R`, and a team of one being `wtln/Explore-v0`."""

import json
import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import wtln

from conftest import REPO, run


@pytest.mark.parametrize(
    "action, comms", [("delta", None), ("grid", None), ("delta", "range_m=5:line_of_sight=true:loss=0.5")]
)
def test_the_team_passes_pettingzoos_parallel_api_test(action, comms):
    env = wtln.parallel_env(robots=3, action=action, comms=comms)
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


def test_following_the_expert_over_a_radio_repeats_wtln_episode(wtln_bin):
    channel = "range_m=5:line_of_sight=true:latency_periods=1"
    cli = run(
        [wtln_bin, "episode", "--planner", f"greedy@{channel}", "--robots", "3",
         "--obstacles", "3", "--map", "2", "--json"],
        cwd=REPO,
    )
    assert cli.returncode == 0, cli.stderr
    want = json.loads(cli.stdout)
    env = wtln.parallel_env(robots=3, map_seed=2022, planners_dir=REPO / "planners", comms=channel)
    env.reset(options={"obstacles": 3, "map": 2})
    while env.agents:
        _, _, _, _, infos = env.step(env.expert("greedy"))
    got = infos["robot_0"]["episode"]
    for field in ("reward", "policy_steps", "failure", "min_robot_clearance_m", "robot_coverage"):
        assert got[field] == want[field], field
    assert len(got["robot_coverage"].split()) == 3


def test_under_a_radio_each_robot_observes_what_it_knows():
    # Robots 1.5 m apart or more that hear only within 0.5 m never hear each other.
    env = wtln.parallel_env(robots=3, map_seed=2022, comms="range_m=0.5")
    obs, _ = env.reset(options={"obstacles": 1, "map": 0})
    starts = env.state()
    rng = np.random.default_rng(1)
    for _ in range(10):
        obs, _, _, _, _ = env.step({a: rng.uniform(-3.0, 3.0, 2) for a in env.agents})
        if not env.agents:
            break
    poses = env.state()
    for i, agent in enumerate(env.possible_agents):
        others = np.delete(starts, i, axis=0)
        others[:, :2] -= poses[i, :2]
        np.testing.assert_allclose(obs[agent]["teammates"], others, atol=1e-6)
    assert not np.array_equal(obs["robot_0"]["maps"], obs["robot_1"]["maps"]), "each keeps its own belief"
    with pytest.raises(ValueError, match="range_m"):
        wtln.parallel_env(robots=2, comms="range_m=-1")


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
