"""The environment in the tools the field trains with: MaskablePPO's action
masks, a unit Box action for SB3's PPO, and workers that never imported
``wtln``."""

import functools
import warnings

import gymnasium as gym
import numpy as np
import pytest

import wtln


def test_grid_action_masks_are_the_feasibility_and_refused_for_a_box():
    env = gym.make("wtln/Explore-v0", action="grid")
    obs, _ = env.reset(seed=3)
    masks = env.unwrapped.action_masks()
    assert masks.dtype == np.bool_ and masks.shape == (env.action_space.n,)
    np.testing.assert_array_equal(masks, obs["feasible"] > 0.5)
    assert 0 < masks.sum() < masks.size, "some points feasible, not all"
    obs, *_ = env.step(int(np.flatnonzero(masks)[0]))
    np.testing.assert_array_equal(env.unwrapped.action_masks(), obs["feasible"] > 0.5)

    envs = wtln.ExploreVectorEnv(num_envs=3, action="grid")
    obs, _ = envs.reset(seed=0)
    np.testing.assert_array_equal(envs.action_masks(), obs["feasible"] > 0.5)
    assert envs.action_masks().shape == (3, envs.single_action_space.n)

    with pytest.raises(ValueError, match='action="grid" only'):
        gym.make("wtln/Explore-v0").unwrapped.action_masks()


def test_unit_actions_are_the_delta_scaled_to_the_action_square():
    unit = wtln.ExploreVectorEnv(num_envs=2, action="unit")
    metres = wtln.ExploreVectorEnv(num_envs=2)
    assert unit.single_action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    e = metres.half_extent_m
    assert e == unit.half_extent_m == metres.single_action_space.high[0]
    unit.reset(seed=5)
    metres.reset(seed=5)
    for _ in range(6):
        delta = metres.expert("mcts")
        obs_a, *rest_a = unit.step(delta / e)
        obs_b, *rest_b = metres.step(delta)
        for k in obs_a:
            np.testing.assert_array_equal(obs_a[k], obs_b[k])
        for x, y in zip(rest_a[:3], rest_b[:3]):
            np.testing.assert_array_equal(x, y)
    with pytest.raises(ValueError, match="action must be one of"):
        wtln.ExploreVectorEnv(num_envs=1, action="polar")


def test_a_spawned_worker_makes_the_env_without_importing_wtln_first():
    # functools.partial of gym.make pickles by reference: the worker imports
    # gymnasium only, and the "wtln:" prefix makes gymnasium import wtln.
    make = functools.partial(gym.make, "wtln:wtln/Explore-v0", action="unit")
    envs = gym.vector.AsyncVectorEnv([make, make], context="spawn")
    try:
        obs, _ = envs.reset(seed=0)
        assert obs["maps"].shape[0] == 2
        obs, reward, terminated, truncated, _ = envs.step(np.zeros((2, 2), np.float32))
        assert reward.shape == (2,) and np.isfinite(reward).all()
    finally:
        envs.close()


def test_sb3_ppo_trains_on_the_unit_action_without_warnings():
    sb3 = pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_checker import check_env

    def action_warnings(env):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        return [w for w in caught if "normalized Box action" in str(w.message)]

    assert action_warnings(gym.make("wtln/Explore-v0")), "SB3 flags the metre Box"
    env = gym.make("wtln/Explore-v0", action="unit")
    assert not action_warnings(env)
    model = sb3.PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(total_timesteps=256)
    action, _ = model.predict(env.reset(seed=1)[0], deterministic=True)
    assert env.action_space.contains(action)


def test_maskable_ppo_runs_on_the_grid_env_without_a_wrapper():
    contrib = pytest.importorskip("sb3_contrib")
    from sb3_contrib.common.maskable.utils import get_action_masks

    env = gym.make("wtln/Explore-v0", action="grid")
    model = contrib.MaskablePPO("MultiInputPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0)
    model.learn(total_timesteps=256)
    obs, _ = env.reset(seed=2)
    for _ in range(5):
        masks = get_action_masks(env)
        action, _ = model.predict(obs, action_masks=masks, deterministic=True)
        assert masks[int(action)], "the masked policy picks a feasible point"
        obs, *_ = env.step(int(action))


def test_rgb_array_frames_show_the_episode_and_record_through_gymnasium(tmp_path):
    env = gym.make("wtln/Explore-v0", render_mode="rgb_array")
    assert env.metadata["render_fps"] == wtln.envs.RENDER_FPS
    env.reset(seed=4)
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.std() > 0, "the map is drawn"
    env.step(np.array([3.0, 0.0], np.float32))
    second = env.render()
    assert second.shape == first.shape and (second != first).any(), "the robot moved, the belief changed"
    assert gym.make("wtln/Explore-v0").unwrapped.render() is None
    with pytest.raises(ValueError, match="render_mode"):
        wtln.ExploreEnv(render_mode="video")
    check = pytest.importorskip("gymnasium.utils.env_checker")
    check.check_env(gym.make("wtln/Explore-v0", render_mode="rgb_array").unwrapped)

    # gymnasium's frame collector, which RecordVideo is built on.
    from gymnasium.wrappers import RenderCollection

    collected = RenderCollection(gym.make("wtln/Explore-v0", render_mode="rgb_array"))
    collected.reset(seed=1)
    for _ in range(3):
        collected.step(collected.action_space.sample())
    frames = collected.render()
    assert len(frames) == 4 and all(f.shape == first.shape for f in frames)

    envs = wtln.ExploreVectorEnv(num_envs=2, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 2 and (frames[0] != frames[1]).any(), "two maps"
