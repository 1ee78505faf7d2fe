"""``GraspEnv``: one grasp environment as a ``gymnasium.Env``."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np

from . import _core

def observation_space(fields: list[tuple[str, str]]) -> gymnasium.spaces.Box:
    """The observation's space: one unbounded float32 entry per field."""
    return gymnasium.spaces.Box(-np.inf, np.inf, shape=(len(fields),), dtype=np.float32)


def action_space(limits: list[float]) -> gymnasium.spaces.Box:
    """The action's space: (v_y m/s, omega rad/s) within ``[control]``'s limits."""
    high = np.asarray(limits, dtype=np.float32)
    return gymnasium.spaces.Box(-high, high, dtype=np.float32)


class GraspEnv(gymnasium.Env):
    """A UR-10 with a passive collar picks up a cuboid (rapier3d, grasp's actor).

    Made by ``grasp_env.make(config=...)`` from a preset in ``assets/config``.

    Observation: float32, the preset's entries, raw (grasp's learner normalises
    them itself; do so in your own code, e.g. Gymnasium's
    ``NormalizeObservation``). ``env.unwrapped.observation_fields`` lists
    (name, meaning) in order, from ``grasp_protocol::config::ObservationField``.

    Action: (v_y, omega): the tool point's speed along the planned path (m/s)
    and the collar's angular speed about the path's turn axis (rad/s), clipped
    to ``[control]``'s limits as the actors clip them. Any float array is taken
    as float64 (no rounding through float32).

    Reward: the report's Table 1 as ``[reward]`` sets it (every step, a fall,
    height gained, on the end effector, +success), plus the preset's shaping
    toward horizontal when ``reward.horizontal_potential`` > 0 and the cost of
    the action's change when ``reward.action_change_penalty`` > 0 (every step
    or only while the cuboid is carried, as
    ``reward.action_change_penalty_scope`` says): the same reward the actors
    send the learner, before any normalisation.

    ``terminated``: success (held horizontal and still for
    ``reward.stable_hold_s``), a fall, or a physics blow-up. ``truncated``: the
    time limit (``episode.time_limit_s``) or a non-finite action.

    Seeds: episode k after ``reset(seed=S)`` is episode k of the seed set
    (``seed_purpose``, base seed S, stream), as ``actor eval --seed S`` runs
    the study set: the same seed and actions give the same episode, bit for
    bit. ``reset(options={"episode_seed": E})`` runs exactly the episode a
    trace names ``episode_seed`` E. A reset without either runs the next
    episode of the set.

    ``info``: at a reset the episode's seed, set, index and draw (friction,
    cuboid, path); at a step the clipped action and the one in effect, the task's status and
    contacts, and at the end ``outcome`` ("success", "fell", "time_limit",
    "physics_blow_up", "invalid_action"), ``episode_return``,
    ``episode_length`` and the draw.

    Rendering: ``render_mode="rgb_array"``; ``render()`` is the side view of
    the current step (``[render]``'s size), ``save_gif(path)`` the episode so
    far, drawn as ``actor eval --render`` draws it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        config: str,
        seed_purpose: str = "training",
        stream: int = 0,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {render_mode!r}: grasp_env renders only 'rgb_array' (or None)")
        self._core = _core.Env(str(config), seed_purpose, int(stream), render_mode == "rgb_array")
        self.render_mode = render_mode
        task = self._core.task
        self.config: dict[str, Any] = json.loads(task.config_json)
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.config["physics"]["control_period_s"])}
        self.observation_fields: list[tuple[str, str]] = list(task.observation_fields)
        self.observation_space = observation_space(self.observation_fields)
        self.action_space = action_space(task.action_limits)
        self._dim = len(self.observation_fields)

    def _obs(self, raw: bytes) -> np.ndarray:
        return np.frombuffer(raw, dtype=np.float32, count=self._dim).copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        episode_seed = options.pop("episode_seed", None)
        if options:
            raise ValueError(f"reset(options=...): unknown keys {sorted(options)}; the one known key is 'episode_seed'")
        if seed is not None and episode_seed is not None:
            raise ValueError("reset(): give seed= or options={'episode_seed': ...}, not both")
        obs, info = self._core.reset(
            None if seed is None else int(seed),
            None if episode_seed is None else int(episode_seed),
        )
        return self._obs(obs), json.loads(info)

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != (2,):
            raise ValueError(f"action has shape {np.shape(action)}; it is (v_y m/s, omega rad/s)")
        obs, reward, terminated, truncated, info = self._core.step(float(a[0]), float(a[1]))
        return self._obs(obs), reward, terminated, truncated, json.loads(info)

    def render(self):
        if self.render_mode is None:
            gymnasium.logger.warn("render() without render_mode: make the environment with render_mode='rgb_array'")
            return None
        height, width = self._core.render_size
        return np.frombuffer(self._core.render_rgb(), dtype=np.uint8).reshape(height, width, 3).copy()

    def save_gif(self, path: str) -> None:
        """Writes the episode so far as an animated GIF (render_mode='rgb_array')."""
        with open(path, "wb") as f:
            f.write(self._core.episode_gif())
