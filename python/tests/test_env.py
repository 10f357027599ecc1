"""The single and the vector environment: gymnasium's checks, spaces,
autoreset, seeding and bad options."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import wtln


@pytest.mark.parametrize("action", ["delta", "grid"])
def test_single_env_passes_gymnasiums_checker(action):
    env = gym.make("wtln/Explore-v0", action=action)
    check_env(env.unwrapped)


def test_vector_env_spaces_shapes_and_dtypes():
    envs = gym.make_vec("wtln/Explore-v0", num_envs=3, vectorization_mode="vector_entry_point", action="grid")
    assert isinstance(envs, wtln.ExploreVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=5)
    assert obs["maps"].shape == (3, 2, 20, 20) and obs["maps"].dtype == np.float32
    assert obs["local"].shape == (3, 1, 40, 40) and obs["local"].dtype == np.float32
    assert obs["state"].shape == (3, 6) and obs["state"].dtype == np.float32
    assert obs["feasible"].shape == (3, 17 * 17) and obs["feasible"].dtype == np.float32
    assert envs.observation_space.contains(obs)
    assert envs.single_action_space == gym.spaces.Discrete(289)
    # Staying (the centre point) is always feasible; the robot cell is marked once.
    assert (obs["feasible"][:, 144] == 1.0).all()
    assert (obs["maps"][:, 1].sum(axis=(1, 2)) == 1.0).all()
    obs, rewards, terminated, truncated, infos = envs.step(np.full(3, 144))
    assert rewards.shape == (3,) and rewards.dtype == np.float64
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert envs.observation_space.contains(obs)


def test_robot_frame_and_obstacle_channel_change_the_maps_shape():
    env = wtln.ExploreEnv(map_frame="robot", obstacle_map=True)
    obs, _ = env.reset(seed=0)
    assert obs["maps"].shape == (3, 39, 39)
    # The robot's cell is the centre, inside the world.
    assert obs["maps"][1, 19, 19] == 1.0


def test_the_coarse_scale_and_frontiers_path_are_four_more_channels():
    env = wtln.ExploreEnv(context_cells=4, frontier_path=True)
    obs, _ = env.reset(seed=0)
    maps = obs["maps"]
    assert maps.shape == (6, 20, 20)
    assert env.observation_space.contains(obs)
    # The paper's channels are the plain environment's.
    plain, _ = wtln.ExploreEnv().reset(seed=0)
    np.testing.assert_array_equal(maps[:2], plain["maps"])
    # 80 m at 4 m around the 20 m world: its corner cells lie outside it, blocked.
    assert maps[3, 0, 0] == 1.0 and maps[2, 0, 0] == 0.0
    # Frontier's path starts in the robot's cell.
    robot = np.unravel_index(np.argmax(maps[1]), maps[1].shape)
    assert maps[4][robot] == 1.0
    with pytest.raises(ValueError, match="world frame"):
        wtln.ExploreEnv(context_cells=4, map_frame="robot")


def test_same_seed_same_observations_other_seed_other_maps():
    def rollout(seed):
        envs = wtln.ExploreVectorEnv(num_envs=2, threads=2)
        obs, _ = envs.reset(seed=seed)
        out = [obs]
        for _ in range(4):
            obs, *_ = envs.step(envs.expert("greedy"))
            out.append(obs)
        return out

    a, b, c = rollout(11), rollout(11), rollout(12)
    for x, y in zip(a, b):
        for key in x:
            np.testing.assert_array_equal(x[key], y[key])
    assert not all(np.array_equal(x["maps"], y["maps"]) for x, y in zip(a, c))


def test_autoreset_next_step_and_episode_info(short_scenario):
    envs = wtln.ExploreVectorEnv(num_envs=2, scenario=short_scenario, action="delta")
    envs.reset(seed=3)
    ended_at = None
    for t in range(12):
        obs, rewards, terminated, truncated, infos = envs.step(np.zeros((2, 2)))
        if (terminated | truncated).any():
            ended_at = t
            break
    assert ended_at is not None, "a 5 s episode must end within 10 policy steps"
    done = terminated | truncated
    assert infos["_episode"].tolist() == done.tolist()
    row = {k: v[done][0] for k, v in infos["episode"].items() if not k.startswith("_")}
    assert row["planner"] == "python" and row["failure"] in ("timeout", "collision", "none")
    assert row["policy_steps"] == ended_at + 1
    # NEXT_STEP: the following step resets the ended environments, ignoring their action.
    obs, rewards, terminated, truncated, infos = envs.step(np.full((2, 2), 4.0))
    assert (rewards[done] == 0.0).all() and not terminated[done].any() and not truncated[done].any()
    assert "episode" not in infos or not infos["_episode"][done].any()


def test_single_env_refuses_a_step_after_the_end(short_scenario):
    env = wtln.ExploreEnv(scenario=short_scenario)
    env.reset(seed=0)
    for _ in range(12):
        *_, term, trunc, info = env.step(np.zeros(2))
        if term or trunc:
            break
    assert "episode" in info
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_call_reaches_the_expert():
    envs = wtln.ExploreVectorEnv(num_envs=2)
    envs.reset(seed=1)
    d = envs.call("expert", "mcts")
    assert d.shape == (2, 2) and d.dtype == np.float64
    assert (np.abs(d) <= 4.0 + 1e-9).all()


@pytest.mark.parametrize(
    "options, match",
    [
        ({"action": "polar"}, "action"),
        ({"map_frame": "ego"}, "map_frame"),
        ({"obstacles": [17]}, "obstacles"),
        ({"map_count": 0}, "map_count"),
        ({"threads": 0}, "threads"),
        ({"grid_points_per_side": 4, "action": "grid"}, "grid_points_per_side"),
        ({"scenario": "/nonexistent/scenario.toml"}, "scenario"),
        ({"speed": 3}, "speed"),
    ],
)
def test_bad_options_raise_naming_the_option(options, match):
    with pytest.raises((ValueError, TypeError), match=match):
        wtln.ExploreVectorEnv(num_envs=2, **options)


def test_bad_actions_and_experts_raise():
    envs = wtln.ExploreVectorEnv(num_envs=2, action="grid")
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="not a point"):
        envs.step(np.array([0, 289]))
    with pytest.raises(ValueError, match="unknown planner"):
        envs.expert("oracle")
    delta = wtln.ExploreVectorEnv(num_envs=1)
    delta.reset(seed=0)
    with pytest.raises(ValueError, match="not finite"):
        delta.step(np.array([[np.nan, 0.0]]))
    with pytest.raises(ValueError, match="both `obstacles` and `map`"):
        delta.reset(options={"map": 3})
