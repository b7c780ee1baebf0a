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
from typing import Any, Dict, List, Optional, Tuple

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _core
from . import render as _render


#: The action's components: (name, unit) in order.
ACTION_NAMES = (("gantry x", "m"), ("gantry y", "m"), ("gantry z", "m"), ("closure", "m"))


class GraspEnv(gym.Env):
    """The soft grasper on its gantry with a box to carry to the target.

    ``scene``: a dict of scene parameters by the names ``--scene-set`` takes
    (``snsgrasp params``, docs/scene.md: ``box_x_m``, ``object_friction``, ...)
    and ``noise`` (m); unknown names are refused; keyword arguments override
    it; ``mass_kg`` is the box mass (kg);
    ``max_time_s``: the episode's time limit (default a trial's, 15 s);
    ``render_mode``: ``None`` (no pictures) or ``"rgb_array"``
    (``render()`` returns side and plan views of the scene, see
    :meth:`render`).

    The action space is a ``Box`` of gantry x, y, z (the scene's travel)
    and closure ``[0, jaw_travel_m]``. Gymnasium leaves out-of-bounds
    actions to the environment: this one refuses them (``ValueError``),
    like a NaN or infinite one, rather than clamping silently; wrap it in
    ``gymnasium.wrappers.ClipAction`` to clamp instead.
    """

    metadata: Dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 240}

    def __init__(
        self,
        scene: Optional[Dict[str, Any]] = None,
        mass_kg: Optional[float] = None,
        max_time_s: Optional[float] = None,
        render_mode: Optional[str] = None,
        **scene_params: Any,
    ) -> None:
        """The scene of ``SceneParams`` with ``scene`` and ``scene_params`` applied (see the class)."""
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode = {render_mode!r}: choose None or one of {self.metadata['render_modes']}"
            )
        self.render_mode = render_mode
        params = dict(scene or {})
        params.update(scene_params)
        if mass_kg is not None:
            params["mass_kg"] = float(mass_kg)
        self._env = _core.Env(json.dumps(params))
        self.params: Dict[str, Any] = json.loads(self._env.params_json())
        self.observation_names = list(_core.Env.observation_names())
        rule = dict(_core.success_rule())
        dt = self.params["dt_s"]
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / dt))}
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
        self._low, self._high = self.action_space.low.tolist(), self.action_space.high.tolist()
        n = len(self.observation_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float64)
        self._steps = 0
        self._ok = 0
        self._obs: Optional[np.ndarray] = None

    def reset(
        self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None
    ) -> Tuple[np.ndarray, Dict[str, Any]]:
        """Rebuilds the initial scene: gantry at home, jaws open, box at its start.

        ``seed`` seeds the environment's ``np_random`` (Gymnasium's rule:
        given once, later resets continue its stream), which draws the seed
        of the sensor noise; the same seed gives the same episode bit for
        bit. ``options`` is accepted for Gymnasium's signature and unused.

        Returns ``(observation, info)``: the observation vector (names in
        ``observation_names``) and ``info`` with the scene's flags
        (``z_stalled``, ``diverged``), ``resting_at_target`` and ``steps``.
        """
        super().reset(seed=seed)
        noise_seed = int(self.np_random.integers(0, 2**63 - 1))
        obs, flags = self._env.reset(noise_seed)
        self._steps = 0
        self._ok = 0
        self._obs = obs
        return obs, self._info(obs, flags, False)

    def _command(self, action: Any) -> List[float]:
        """The action as four floats; refuses a wrong shape, NaN, inf and out-of-bounds values."""
        if isinstance(action, np.ndarray) and action.dtype == np.float64 and action.shape == (4,):
            v = action.tolist()
        else:
            try:
                a = np.asarray(action, dtype=np.float64)
            except (TypeError, ValueError):
                raise ValueError(f"action = {action!r} is not an array of 4 numbers") from None
            if a.shape != (4,):
                raise ValueError(
                    f"action must have shape (4,): gantry x, y, z (m) and closure (m); got {a.shape}"
                )
            v = a.tolist()
        lo, hi = self._low, self._high
        # One chained comparison per component: False for NaN as for out of bounds.
        if lo[0] <= v[0] <= hi[0] and lo[1] <= v[1] <= hi[1] and lo[2] <= v[2] <= hi[2] and lo[3] <= v[3] <= hi[3]:
            return v
        for i, ((name, unit), x) in enumerate(zip(ACTION_NAMES, v)):
            if not np.isfinite(x):
                raise ValueError(f"action[{i}] ({name}) = {x}: must be a finite number of {unit}")
            if not lo[i] <= x <= hi[i]:
                raise ValueError(
                    f"action[{i}] ({name}) = {x} {unit}: outside the action space "
                    f"[{lo[i]}, {hi[i]}] {unit} (wrap the env in gymnasium.wrappers.ClipAction to clamp)"
                )
        return v

    def step(self, action: Any) -> Tuple[np.ndarray, float, bool, bool, Dict[str, Any]]:
        """One physics step (``dt_s``) toward ``action``: gantry set-point x, y, z (m) and jaw closure (m).

        ``action``: 4 finite numbers inside ``action_space``; a NaN, an
        infinity or a value outside the bounds raises ``ValueError`` naming
        the component, its value and the bounds (nothing is clamped).

        Returns ``(observation, reward, terminated, truncated, info)``:
        reward 1.0 while the box rests released within ``success_radius_m``
        of the target, else 0.0; ``terminated`` once that has held for
        ``settle_s`` (a trial's success) or the physics diverged;
        ``truncated`` at the time limit; ``info`` as :meth:`reset`'s.
        """
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        x, y, z, closure = self._command(action)
        obs, flags = self._env.step(x, y, z, closure)
        self._obs = obs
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

    def render(self) -> Optional[np.ndarray]:
        """The current state as a picture, per ``render_mode``.

        ``None`` mode: returns ``None``. ``"rgb_array"``: a ``uint8`` array
        ``[H, W, 3]``: on the left the side view (x across, height above the
        floor up; floor shaded, target marked), on the right the plan view
        (x across, y up; the target a disc of ``success_radius_m``), 400
        pixels per metre (fewer where the travel would make a view wider
        than 300 pixels), drawn from the state (box, pads, arms, carriage,
        rod) without any other dependency. Raises ``ResetNeeded`` before
        the first ``reset``.
        """
        if self.render_mode is None:
            return None
        if self._obs is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        v = self._obs.tolist()
        idx = {n: i for i, n in enumerate(self.observation_names)}

        def field(name, n):
            return [v[idx[f"{name}[{i}]"]] for i in range(n)]

        state = {
            "gantry_m": field("gantry_m", 3),
            "jaw_positions_m": field("jaw_positions_m", 3),
            "object_position_m": field("object_position_m", 3),
            "object_rotation": field("object_rotation", 4),
        }
        return _render.draw(self.params, state, self._radius)

    def _info(self, obs, flags, resting: bool) -> Dict[str, Any]:
        flags["resting_at_target"] = resting
        flags["steps"] = self._steps
        return flags
