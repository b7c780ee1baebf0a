"""The grasper scene as a Gymnasium (1.x) environment.

One ``step`` is one physics step (``dt_s``, 1/240 s by default) of the Rust
scene. The action is the command the SNS controller gives: gantry set-point
x, y, z (m, gantry frame, z negative downward) and jaw closure (m of jaw
travel, 0 = open). The observation is every numeric field of the scene's
``Observation`` in field order (names in ``observation_names``); boolean
fields, if any, are in ``info``.

Reward: 1 for each step in which the box rests released within
``success_radius_m`` of the target (the success test of a trial, evaluated
per step), else 0. The episode terminates when that has held for
``settle_s`` (a trial's success) and is truncated after ``max_time_s``.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core


class GraspEnv(gym.Env):
    """The soft grasper on its gantry with a box to carry to the target.

    ``scene``: a dict of scene parameters by the names ``--scene-set`` takes
    (``snsgrasp params``, docs/scene.md: ``box_x_m``, ``object_friction``, ...)
    and ``noise`` (m); unknown names are refused; keyword arguments override
    it; ``mass_kg`` is the box mass (kg).
    """

    metadata: Dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        scene: Optional[Dict[str, Any]] = None,
        mass_kg: Optional[float] = None,
        max_time_s: Optional[float] = None,
        render_mode: Optional[str] = None,
        **scene_params: Any,
    ) -> None:
        if render_mode is not None:
            raise ValueError(f"render_mode = {render_mode!r}: GraspEnv does not render")
        params = dict(scene or {})
        params.update(scene_params)
        if mass_kg is not None:
            params["mass_kg"] = float(mass_kg)
        self._env = _core.Env(json.dumps(params))
        self.params: Dict[str, Any] = json.loads(self._env.params_json())
        self.observation_names = list(_core.Env.observation_names())
        rule = dict(_core.success_rule())
        dt = self.params["dt_s"]
        limit = rule["trial_s"] if max_time_s is None else float(max_time_s)
        if not (np.isfinite(limit) and limit > 0):
            raise ValueError(f"max_time_s = {max_time_s} must be a positive number of s")
        self._max_steps = int(round(limit / dt))
        self._settle_steps = int(round(rule["settle_s"] / dt))
        self._radius = rule["success_radius_m"]
        self._released = rule["released_force_n"]
        self._tolerance = rule["resting_tolerance_m"]
        self._rest_z = 0.5 * self.params["object_size_m"][2]
        self._target_xy = [float(t) for t in self.params["target_m"]]
        idx = {n: i for i, n in enumerate(self.observation_names)}
        self._obj = [idx[f"object_position_m[{i}]"] for i in range(3)]
        self._force = [idx[f"jaw_contact_forces_n[{i}]"] for i in range(3)]
        p = self.params
        low = [p["travel_x_m"][0], p["travel_y_m"][0], p["travel_z_m"][0], 0.0]
        high = [p["travel_x_m"][1], p["travel_y_m"][1], p["travel_z_m"][1], p["jaw_travel_m"]]
        self.action_space = spaces.Box(
            np.array(low, dtype=np.float64), np.array(high, dtype=np.float64), dtype=np.float64
        )
        n = len(self.observation_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        self._steps = 0
        self._ok = 0

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        noise_seed = int(self.np_random.integers(0, 2**63 - 1))
        obs, flags = self._env.reset(noise_seed)
        self._steps = 0
        self._ok = 0
        return obs, self._info(obs, flags, False)

    def step(self, action):
        a = action.tolist() if isinstance(action, np.ndarray) else list(action)
        if len(a) != 4 or (isinstance(action, np.ndarray) and action.ndim != 1):
            raise ValueError(
                f"action must have shape (4,): gantry x, y, z (m) and closure (m); got {np.shape(action)}"
            )
        obs, flags = self._env.step(float(a[0]), float(a[1]), float(a[2]), float(a[3]))
        self._steps += 1
        v = obs.tolist()
        i, j, k = self._obj
        f0, f1, f2 = self._force
        dx, dy = v[i] - self._target_xy[0], v[j] - self._target_xy[1]
        resting = (
            dx * dx + dy * dy < self._radius * self._radius
            and abs(v[k] - self._rest_z) < self._tolerance
            and v[f0] + v[f1] + v[f2] < self._released
        )
        self._ok = self._ok + 1 if resting else 0
        terminated = self._ok >= self._settle_steps or bool(flags.get("diverged", False))
        truncated = not terminated and self._steps >= self._max_steps
        return obs, 1.0 if resting else 0.0, terminated, truncated, self._info(obs, flags, resting)

    def _info(self, obs, flags, resting: bool) -> Dict[str, Any]:
        flags["resting_at_target"] = resting
        flags["steps"] = self._steps
        return flags
