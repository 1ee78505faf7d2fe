"""grasp's task from Python: a UR-10 with a passive collar picks up a cuboid.

The simulation is grasp's actor (rapier3d, Rust), linked into
``grasp_env._core``; no libtorch. ``make`` returns one ``gymnasium.Env``
(``GraspEnv``), ``make_vec`` a vector environment stepped in Rust threads
(``GraspVectorEnv``, autoreset ``NEXT_STEP``). Both take a config file from
the repository's ``assets/config`` (``report.toml``, ``fast.toml``,
``robust.toml``) or one of your own.

    import grasp_env
    env = grasp_env.make(config="assets/config/robust.toml")
    obs, info = env.reset(seed=7)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

The observation's entries of each preset, with their meanings, are
``env.unwrapped.observation_fields`` (from ``grasp_protocol``, the one table
the Rust code and the docs use).
"""

from __future__ import annotations

from .env import GraspEnv
from .vector import GraspVectorEnv

__all__ = ["GraspEnv", "GraspVectorEnv", "make", "make_vec"]


def make(config: str, **kwargs) -> GraspEnv:
    """One environment of ``config`` (a TOML path); kwargs: ``seed_purpose``
    ("training", "evaluation", "final_evaluation", "study"), ``stream``,
    ``render_mode`` ("rgb_array" or None)."""
    return GraspEnv(config, **kwargs)


def make_vec(config: str, num_envs: int, **kwargs) -> GraspVectorEnv:
    """``num_envs`` environments of ``config``, stepped in Rust threads;
    kwargs: ``seed_purpose``, ``stream``, ``threads`` (default: the CPUs)."""
    return GraspVectorEnv(config, num_envs, **kwargs)


# gymnasium.make("grasp_env/Grasp-v0", config=...) and gymnasium.make_vec(...) work too.
import gymnasium as _gymnasium

_gymnasium.register(
    id="grasp_env/Grasp-v0",
    entry_point="grasp_env.env:GraspEnv",
    vector_entry_point="grasp_env.vector:GraspVectorEnv",
)
