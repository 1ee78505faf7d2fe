"""``GraspVectorEnv``: N grasp environments stepped in Rust threads."""

from __future__ import annotations

import json
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import action_space, observation_space


class GraspVectorEnv(VectorEnv):
    """``num_envs`` grasp environments, stepped together in Rust threads with the GIL released.

    Made by ``grasp_env.make_vec(config=..., num_envs=N)``. Each sub-environment
    is a ``GraspEnv`` (observation, action, reward and flags as there).

    Autoreset: Gymnasium's ``AutoresetMode.NEXT_STEP`` (its default): the step
    that ends an episode returns its last observation with terminated or
    truncated; the next ``step`` resets that sub-environment, ignores its
    action, and returns the new episode's first observation with reward 0 and
    both flags false.

    Seeds: after ``reset(seed=S)`` sub-environment i runs episodes i, i + N,
    i + 2N, ... of the seed set (``seed_purpose``, base seed S, stream): the
    N sub-environments together run exactly the episodes ``actor eval --seed
    S`` runs (purpose "study"), the same draws bit for bit.

    ``infos``: ``episode_seed`` (every sub-environment, each step); where an
    episode ended this step (mask ``_outcome``), ``outcome``,
    ``episode_return``, ``episode_length`` and ``draw``; where one started
    (mask ``_reset``), ``reset`` (its reset info).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        config: str,
        num_envs: int,
        seed_purpose: str = "training",
        stream: int = 0,
        threads: int | None = None,
    ) -> None:
        import os

        threads = int(threads or os.cpu_count() or 1)
        self._core = _core.VecEnv(str(config), int(num_envs), seed_purpose, int(stream), threads)
        self.num_envs = int(num_envs)
        task = self._core.task
        self.config: dict[str, Any] = json.loads(task.config_json)
        self.observation_fields: list[tuple[str, str]] = list(task.observation_fields)
        self.single_observation_space = observation_space(self.observation_fields)
        self.single_action_space = action_space(task.action_limits)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._dim = len(self.observation_fields)

    def _obs(self, raw: bytes) -> np.ndarray:
        return np.frombuffer(raw, dtype=np.float32).reshape(self.num_envs, self._dim).copy()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        if options:
            raise ValueError(f"reset(options=...): GraspVectorEnv takes none, got {sorted(options)}")
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError("reset(seed=...): one int, the seed set's base seed (sub-environments interleave its episodes)")
        obs, infos = self._core.reset(None if seed is None else int(seed))
        resets = [json.loads(i) for i in infos]
        return self._obs(obs), {
            "episode_seed": np.array([r["episode_seed"] for r in resets], dtype=np.uint64),
            "reset": np.array(resets, dtype=object),
            "_reset": np.ones(self.num_envs, dtype=bool),
        }

    def step(self, actions):
        a = np.ascontiguousarray(np.asarray(actions, dtype=np.float64).reshape(self.num_envs, 2))
        obs, rewards, terminated, truncated, resets, ends = self._core.step(a.tobytes())
        infos: dict[str, Any] = {"episode_seed": np.array(self._core.episode_seeds, dtype=np.uint64)}
        if resets:
            infos["reset"] = np.full(self.num_envs, None, dtype=object)
            infos["_reset"] = np.zeros(self.num_envs, dtype=bool)
            for i, info in resets:
                infos["reset"][i] = json.loads(info)
                infos["_reset"][i] = True
        if ends:
            infos["outcome"] = np.full(self.num_envs, "", dtype=object)
            infos["episode_return"] = np.zeros(self.num_envs)
            infos["episode_length"] = np.zeros(self.num_envs, dtype=np.int64)
            infos["draw"] = np.full(self.num_envs, None, dtype=object)
            mask = np.zeros(self.num_envs, dtype=bool)
            for i, outcome, ret, length, draw in ends:
                infos["outcome"][i] = outcome
                infos["episode_return"][i] = ret
                infos["episode_length"][i] = length
                infos["draw"][i] = json.loads(draw)
                mask[i] = True
            for key in ("outcome", "episode_return", "episode_length", "draw"):
                infos["_" + key] = mask
        return (
            self._obs(obs),
            np.frombuffer(rewards, dtype=np.float64).copy(),
            np.frombuffer(terminated, dtype=np.uint8).astype(bool),
            np.frombuffer(truncated, dtype=np.uint8).astype(bool),
            infos,
        )
