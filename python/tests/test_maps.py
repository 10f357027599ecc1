"""Environments on a map file (a ROS map_server YAML): the same episodes as
`wtln episode --map FILE`, observations of the paper's sizes, and bad
options refused."""

import json

import gymnasium as gym
import numpy as np
import pytest

import wtln

from conftest import REPO, run

SANDBOX = REPO / "scenarios" / "maps" / "ros" / "tb3_sandbox.yaml"
DEPOT = REPO / "scenarios" / "maps" / "ros" / "depot.yaml"
#: The seed of the buildings scenario (scenarios/buildings.toml), which the
#: CLI draws a map file's starts and targets with.
BUILDINGS_SEED = 2026


def test_a_map_file_env_has_the_paper_envs_spaces():
    paper = gym.make("wtln/Explore-v0", action="grid")
    building = gym.make("wtln/Explore-v0", action="grid", map=SANDBOX)
    assert building.observation_space == paper.observation_space
    assert building.action_space == paper.action_space
    obs, _ = building.reset(seed=3)
    assert building.observation_space.contains(obs)


@pytest.mark.parametrize("robots, draw", [(1, 0), (3, 2)])
def test_following_the_expert_on_a_ros_map_repeats_wtln_episode(wtln_bin, robots, draw):
    cli = run(
        [wtln_bin, "episode", "--planner", "frontier", "--map", str(SANDBOX), "--robots", str(robots),
         "--draw", str(draw), "--json"],
        cwd=REPO,
    )
    assert cli.returncode == 0, cli.stderr
    want = json.loads(cli.stdout)
    env = wtln.parallel_env(robots=robots, map=SANDBOX, map_seed=BUILDINGS_SEED)
    env.reset(options={"map": draw})
    while env.agents:
        _, _, _, _, infos = env.step(env.expert("frontier"))
    got = infos["robot_0"]["episode"]
    assert got["map_hash"] == want["map_hash"]
    for field in ("reward", "policy_steps", "success", "failure", "coverage_99_s", "coverage_99_path_m"):
        assert got[field] == want[field], field


def test_random_boxes_and_a_map_file_are_refused_together():
    with pytest.raises(ValueError, match="map file has no random boxes"):
        gym.make("wtln/Explore-v0", map=SANDBOX, obstacles=2)
    env = gym.make("wtln/Explore-v0", map=SANDBOX)
    with pytest.raises(ValueError, match="choose a draw with `map` alone"):
        env.reset(options={"obstacles": 1, "map": 0})


def test_a_missing_map_file_is_named(tmp_path):
    missing = tmp_path / "nowhere.yaml"
    with pytest.raises(ValueError, match="nowhere.yaml"):
        gym.make("wtln/Explore-v0", map=missing)


def test_eight_robots_start_together_on_a_ros_map():
    env = wtln.parallel_env(robots=8, map=DEPOT, map_seed=BUILDINGS_SEED)
    obs, _ = env.reset(options={"map": 1})
    assert len(obs) == 8
    assert all(o["teammates"].shape == (7, 3) for o in obs.values())
    # Depot starts: every teammate within the buildings' 6 m depot radius of robot 0.
    distances = np.linalg.norm(obs["robot_0"]["teammates"][:, :2], axis=1)
    assert (distances <= 6.0 + 1e-9).all()
