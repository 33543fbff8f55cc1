"""The Gymnasium environments as a user meets them."""

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import c2f
from c2f.envs import env_id

NAMES = c2f.names()


def test_every_task_and_object_is_registered():
    assert len(NAMES) == 15
    for n in NAMES:
        assert env_id(n) in gym.registry, n
    assert env_id("knife") == "c2f/Knife-v0"


@pytest.mark.parametrize("name", NAMES)
def test_check_env_passes(name):
    env = gym.make(env_id(name), render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_bottleneck_mode_passes_check_env():
    env = gym.make("c2f/Kettle-v0", action_space="bottleneck")
    check_env(env.unwrapped)


def test_seeded_reset_is_deterministic_and_walks_the_bench_draw():
    env = gym.make("c2f/Mug-v0")
    o1, i1 = env.reset(seed=7)
    _, i2 = env.reset()
    o3, i3 = env.reset(seed=7)
    assert i1["pose_index"] == 0 and i2["pose_index"] == 1 and i3["pose_index"] == 0
    np.testing.assert_array_equal(i1["object_pose"], i3["object_pose"])
    np.testing.assert_array_equal(o1["image"], o3["image"])
    assert not np.array_equal(i1["object_pose"], i2["object_pose"])
    _, i4 = env.reset(seed=7, options={"pose": 1})
    np.testing.assert_array_equal(i4["object_pose"], i2["object_pose"])


def test_a_trial_at_the_true_bottleneck_succeeds_on_a_task():
    env = gym.make("c2f/Lid-v0", action_space="bottleneck")
    _, info = env.reset(seed=0)
    b = info["bottleneck"]
    _, reward, terminated, truncated, info = env.step(np.array([b[0], b[1], b[3]]))
    assert terminated and not truncated
    assert info["is_success"] and reward == 1.0, info
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([b[0] + 0.06, b[1], b[3]]))
    assert not info["is_success"] and reward == 0.0
    assert isinstance(info["reason"], str) and info["reason"], info


def test_twist_steps_move_the_tcp_and_time_out():
    env = gym.make("c2f/Mug-v0", max_steps=5)
    obs, _ = env.reset(seed=0)
    z0 = obs["tcp_pose"][2]
    down = np.zeros(7)
    down[2] = 0.05  # +z of the tcp frame points down, toward the table
    truncated = False
    for _ in range(5):
        obs, _, terminated, truncated, info = env.step(down)
    assert truncated and not terminated
    assert abs(obs["tcp_pose"][2] - z0) > 0.005, (z0, obs["tcp_pose"])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(down)


def test_bad_actions_and_names_are_refused():
    env = gym.make("c2f/Mug-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="7 values"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(7, np.nan))
    with pytest.raises(ValueError, match="knife"):
        c2f.envs.C2FEnv("mugg")
    with pytest.raises(ValueError, match="action_space"):
        c2f.envs.C2FEnv("mug", action_space="joints")


def test_vector_env_with_two_worker_processes():
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("c2f/Mug-v0") for _ in range(2)])
    obs, infos = envs.reset(seed=[3, 4])
    assert obs["image"].shape == (2, 64, 64, 3) and obs["image"].dtype == np.uint8
    assert not np.array_equal(obs["image"][0], obs["image"][1])
    obs, rew, term, trunc, infos = envs.step(np.zeros((2, 7)))
    assert obs["tcp_pose"].shape == (2, 7)
    envs.close()
    # The same seed in this process gives the same first image as worker 0 did.
    single = gym.make("c2f/Mug-v0")
    o, _ = single.reset(seed=3)
    o2, *_ = single.step(np.zeros(7))
    np.testing.assert_array_equal(o2["image"], obs["image"][0])


@pytest.mark.parametrize("first", ["mujoco", "c2f"])
def test_import_next_to_mujoco(first):
    # MuJoCo's own Python package and c2f in one process, in either order (one libmujoco).
    pytest.importorskip("mujoco")
    code = f"""
import {first}
import mujoco, c2f, gymnasium as gym
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><geom size='.1'/></body></worldbody></mujoco>")
d = mujoco.MjData(m); mujoco.mj_step(m, d)
env = gym.make("c2f/Mug-v0"); obs, _ = env.reset(seed=0)
assert m.ngeom == 1 and obs["image"].std() > 1
print("ok", mujoco.__version__)
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and "ok" in r.stdout, r.stderr


def test_an_environment_of_your_own_object(tmp_path):
    f = tmp_path / "crate.xml"
    f.write_text(
        '<mujoco><worldbody><body name="object" mocap="true" pos="0.6 0 0">'
        '<geom type="box" size="0.05 0.03 0.04" pos="0 0 0.04" rgba="0.8 0.4 0.1 1" contype="2" conaffinity="3"/>'
        "</body></worldbody></mujoco>"
    )
    env = c2f.envs.C2FEnv(object_file=str(f), action_space="bottleneck")
    assert env.name == "crate"
    check_env(env)
    _, info = env.reset(seed=0)
    b = info["bottleneck"]
    *_, info = env.step(np.array([b[0], b[1], b[3]]))
    assert info["is_success"], info
