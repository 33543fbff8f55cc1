"""The tasks and reaching objects as Gymnasium environments.

Every environment resets to exactly the object pose the benches draw: ``reset(seed=S)`` starts
at pose 0 of ``c2f bench … --seed S`` and each following ``reset()`` takes the next pose of that
draw (``options={"pose": i}`` picks pose i). Observations are dicts: ``image`` (the 64 × 64 wrist
RGB, uint8), ``tcp_pose`` (x, y, z in m, quaternion w, x, y, z, as the robot believes it) and
``gripper`` (the finger opening per side, m).

Two action spaces (``action_space=``):

Episodes end on success, at the end of a trial, or after ``max_steps`` control steps (default:
the benches' 60 s approach budget plus the demo's length); ``gymnasium.make(...,
max_episode_steps=N)`` adds Gymnasium's own time limit as usual.

- ``"twist"`` (the demo's own): a tcp-frame twist and the gripper, one control step per ``step``:
  (vx, vy, vz m/s, wx, wy, wz rad/s, gripper m). A task succeeds when its condition holds; a
  reaching object when the tcp is at its bottleneck within ``success_mm`` and ``success_deg``.
- ``"bottleneck"`` (coarse-to-fine): a bottleneck estimate (x, y m, yaw rad, robot frame); one
  ``step`` is one trial of the paper's protocol (a straight-line approach to it at the true
  bottleneck height, then the demo's replay) and ends the episode.

``info`` carries ``is_success``, ``reason`` (why it failed), the task's metrics and the tcp's
error to the true bottleneck, the seed and pose index, the object pose and the bottleneck.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

TASKS = ["bottle", "plate", "screwdriver", "lid", "hammer", "scoop", "knife", "plug"]


def env_id(name: str) -> str:
    """The Gymnasium id of a task or object: ``knife`` -> ``c2f/Knife-v0``."""
    return "c2f/" + "".join(p.capitalize() for p in name.replace("_", "-").split("-")) + "-v0"


class C2FEnv(gym.Env):
    """One task or reaching object of the harness (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        name: str | None = None,
        *,
        action_space: str = "twist",
        render_mode: str | None = None,
        object_file: str | None = None,
        config: str | None = None,
        pose_range: str = "inside",
        bottleneck_seed: int = 0,
        max_steps: int | None = None,
        success_mm: float = 10.0,
        success_deg: float = 5.0,
    ):
        if action_space not in ("twist", "bottleneck"):
            raise ValueError(f"action_space {action_space!r}: use 'twist' or 'bottleneck'")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: only 'rgb_array' (or None) is supported")
        if name is None and object_file is None:
            raise ValueError("give a task or object name (see c2f.names()) or object_file=")
        self._env = _native.Env(
            name or "",
            config=config,
            pose_range=pose_range,
            bottleneck_seed=bottleneck_seed,
            object_file=object_file,
            success_mm=success_mm,
            success_deg=success_deg,
        )
        self.name = self._env.name
        self.mode = action_space
        self.render_mode = render_mode
        h, w, c = self._env.image_shape
        self.observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, (h, w, c), np.uint8),
                # Position (m, within the arm's reach) and unit quaternion (w, x, y, z).
                "tcp_pose": spaces.Box(
                    np.array([-2.0, -2.0, -2.0, -1.0, -1.0, -1.0, -1.0]), np.array([2.0, 2.0, 2.0, 1, 1, 1, 1.0]),
                    dtype=np.float64,
                ),
                "gripper": spaces.Box(0.0, 0.1, (1,), np.float64),
            }
        )
        if action_space == "twist":
            v, wz = self._env.speed_caps
            hi = np.array([v, v, v, wz, wz, wz, 0.05], dtype=np.float64)
            lo = np.array([-v, -v, -v, -wz, -wz, -wz, 0.0], dtype=np.float64)
            self.action_space = spaces.Box(lo, hi, dtype=np.float64)
        else:
            cx, cy, side, _ = self._env.task_space
            half = side / 2 + 0.1
            self.action_space = spaces.Box(
                np.array([cx - half, cy - half, -math.pi]), np.array([cx + half, cy + half, math.pi]), dtype=np.float64
            )
        if max_steps is None:
            # The benches' approach budget (60 s) plus the demo's length.
            max_steps = int(60 * self._env.control_hz) + self._env.demo_steps
        if int(max_steps) < 1:
            raise ValueError(f"max_steps {max_steps}: at least 1")
        self.max_steps = int(max_steps)
        self._seed = 0
        self._index = -1
        self._done = True

    def _info(self, outcome: dict[str, Any] | None = None) -> dict[str, Any]:
        info = self._env.info()
        if outcome is not None:
            info["is_success"] = bool(outcome["success"])
            info["reason"] = outcome["reason"]
            info.update(outcome["metrics"])
        else:
            info["is_success"] = False
            info["reason"] = None
        return info

    @staticmethod
    def _obs(o: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        o["gripper"] = np.clip(o["gripper"], 0.0, 0.1)
        return o

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if seed is not None:
            if seed < 0 or seed >= 2**64:
                raise ValueError(f"seed {seed}: must be in [0, 2**64)")
            self._seed, self._index = int(seed), 0
        else:
            self._index += 1
        if options and "pose" in options:
            self._index = int(options["pose"])
        obs = self._env.reset(self._seed, max(self._index, 0))
        self._index = max(self._index, 0)
        self._done = False
        return self._obs(obs), self._info()

    def step(self, action):
        if self._done:
            raise RuntimeError("step() after the episode ended: call reset() first")
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if self.mode == "twist":
            if a.shape != (7,):
                raise ValueError(f"a twist action has 7 values (vx, vy, vz, wx, wy, wz, gripper), got shape {a.shape}")
            obs, out = self._env.step_twist(np.clip(a, self.action_space.low, self.action_space.high))
            terminated = bool(out["terminated"])
            truncated = (not terminated) and self._env.info()["steps"] >= self.max_steps
        else:
            if a.shape != (3,):
                raise ValueError(f"a bottleneck action has 3 values (x m, y m, yaw rad), got shape {a.shape}")
            obs, out = self._env.attempt(float(a[0]), float(a[1]), float(a[2]))
            terminated, truncated = True, False
        self._done = terminated or truncated
        reward = 1.0 if out["success"] else 0.0
        return self._obs(obs), reward, terminated, truncated, self._info(out)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render()
        return None

    def close(self):
        self._env = None


def _register() -> None:
    for name in _native.names():
        gid = env_id(name)
        if gid not in gym.registry:
            gym.register(id=gid, entry_point="c2f.envs:C2FEnv", kwargs={"name": name}, disable_env_checker=False)


_register()
