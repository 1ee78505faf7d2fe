"""grasp_env's tests, run by tests/tests/python_env.rs (one case per call):

    python3 -S python/tests/test_grasp_env.py CASE [--config FILE] [--trace FILE] [--seed S]

CASE is one of the functions below whose name starts with ``case_``. Exits 0
when the case holds, 1 with the failed assertion otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections import defaultdict

import numpy as np

import grasp_env


def trace_episodes(path: str) -> list[list[dict]]:
    """The trace's lines, grouped by episode, in order."""
    episodes: dict[int, list[dict]] = defaultdict(list)
    with open(path) as f:
        for line in f:
            step = json.loads(line)
            episodes[step["episode"]].append(step)
    return [episodes[k] for k in sorted(episodes)]


def trace_observation(step: dict, fields: list[tuple[str, str]]) -> np.ndarray:
    names = [name for name, _ in fields]
    assert list(step["observation"]) == names, f"the trace's fields {list(step['observation'])} are not {names}"
    return np.array([step["observation"][n] for n in names], dtype=np.float32)


def trace_action(step: dict) -> list[float]:
    return [step["info"]["action"]["v_y_m_s"], step["info"]["action"]["omega_rad_s"]]


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def case_check_env(args) -> None:
    """Gymnasium's own checker passes, on the class and through gymnasium.make."""
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        check_env(grasp_env.make(config=args.config), skip_render_check=True)
        check_env(gymnasium.make("grasp_env/Grasp-v0", config=args.config, render_mode="rgb_array").unwrapped)
    # The checker's advice (unbounded observations, a physical action range)
    # is a warning; anything else it says is shown.
    for w in seen:
        print("check_env:", w.message, file=sys.stderr)


def case_trace_bit_for_bit(args) -> None:
    """The trace's actions replayed give its episodes bit for bit: seeds, draws, observations, rewards, ends."""
    env = grasp_env.make(config=args.config, seed_purpose="study")
    # Before any seeded reset the set's base seed is 0, and a first reset runs its episode 0.
    assert env.reset()[1]["episode_index"] == 0
    episodes = trace_episodes(args.trace)
    assert len(episodes) >= 2, "the trace has fewer than two episodes"
    steps = 0
    for k, episode in enumerate(episodes):
        # The first reset seeds the set; later ones walk it, as actor eval does.
        obs, info = env.reset(seed=args.seed) if k == 0 else env.reset()
        first = episode[0]
        assert info["episode_seed"] == first["episode_seed"], (k, info["episode_seed"], first["episode_seed"])
        assert info["episode_index"] == k
        assert info["draw"] == first["draw"], f"episode {k}: draws differ"
        assert obs.dtype == np.float32 and env.observation_space.contains(obs)
        for step in episode:
            obs, reward, terminated, truncated, info = env.step(trace_action(step))
            want = trace_observation(step, env.unwrapped.observation_fields)
            assert same_bits(obs, want), f"episode {k} step {step['step']}: {obs} != {want}"
            assert reward == step["reward"], f"episode {k} step {step['step']}: reward {reward!r} != {step['reward']!r}"
            assert (terminated, truncated) == (step["terminal"], step["truncated"]), (k, step["step"])
            steps += 1
        assert terminated or truncated, f"episode {k} did not end where the trace's did"
        end = episode[-1]["end"]
        assert info["end"] == end, (info["end"], end)
        assert info["episode_length"] == len(episode)
        assert info["episode_return"] == sum(s["reward"] for s in episode)
        # Exactly the episode again, by its seed.
        obs_again, info_again = env.reset(options={"episode_seed": first["episode_seed"]})
        assert info_again["draw"] == first["draw"] and info_again["episode_index"] is None
        # ... and the walk of the set goes on from where it was.
        if k + 1 < len(episodes):
            env.reset(seed=args.seed)
            for _ in range(k):
                env.reset()
    print(f"{len(episodes)} episodes, {steps} steps: bit for bit", file=sys.stderr)


def case_vector_matches_trace(args) -> None:
    """N sub-environments run the trace's episodes interleaved (i, i + N, ...), bit for bit, with NEXT_STEP autoreset."""
    episodes = trace_episodes(args.trace)
    n = 2
    assert len(episodes) >= 2 * n, "the trace needs at least 2N episodes"
    envs = grasp_env.make_vec(args.config, n, seed_purpose="study", threads=2)
    fields = envs.observation_fields
    obs, infos = envs.reset(seed=args.seed)
    assert obs.shape == (n, len(fields)) and obs.dtype == np.float32
    assert list(infos["episode_seed"]) == [episodes[i][0]["episode_seed"] for i in range(n)]
    # Per sub-environment: which trace episode it runs, and its step in it.
    current = list(range(n))
    position = [0] * n
    done = [False] * n
    finished = 0
    while finished < 2 * n:
        actions = np.zeros((n, 2))
        for i in range(n):
            if not done[i] and current[i] < len(episodes):
                actions[i] = trace_action(episodes[current[i]][position[i]])
        obs, rewards, terminated, truncated, infos = envs.step(actions)
        for i in range(n):
            if done[i]:
                # NEXT_STEP: this step reset it; its next episode is i + N further on.
                assert infos["_reset"][i] and rewards[i] == 0.0 and not terminated[i] and not truncated[i]
                current[i] += n
                position[i] = 0
                done[i] = False
                if current[i] < len(episodes):
                    assert infos["reset"][i]["episode_seed"] == episodes[current[i]][0]["episode_seed"]
                    assert infos["reset"][i]["draw"] == episodes[current[i]][0]["draw"]
                continue
            if current[i] >= len(episodes):
                continue
            step = episodes[current[i]][position[i]]
            assert same_bits(obs[i], trace_observation(step, fields)), (i, current[i], step["step"])
            assert rewards[i] == step["reward"], (i, current[i], step["step"])
            assert (terminated[i], truncated[i]) == (step["terminal"], step["truncated"]), (i, current[i], step["step"])
            position[i] += 1
            if terminated[i] or truncated[i]:
                assert position[i] == len(episodes[current[i]])
                assert infos["_outcome"][i] and infos["episode_length"][i] == position[i]
                assert infos["draw"][i] == episodes[current[i]][0]["draw"]
                done[i] = True
                finished += 1
    print(f"{finished} episodes over {n} sub-environments: bit for bit", file=sys.stderr)


def case_render(args) -> None:
    """render() is the side view as RGB; save_gif() writes the episode as a GIF."""
    env = grasp_env.make(config=args.config, render_mode="rgb_array")
    env.reset(seed=1)
    first = env.render()
    height, width = env.unwrapped.config["render"]["height_px"], env.unwrapped.config["render"]["width_px"]
    assert first.shape == (height, width, 3) and first.dtype == np.uint8
    assert len(np.unique(first.reshape(-1, 3), axis=0)) > 4, "the frame is nearly one colour"
    for _ in range(10):
        env.step([0.1, 2.0])
    later = env.render()
    assert not np.array_equal(first, later), "the view did not change while the arm moved"
    path = args.out + "/episode.gif"
    env.save_gif(path)
    with open(path, "rb") as f:
        assert f.read(6) == b"GIF89a"
    assert grasp_env.make(config=args.config).render() is None


def expect_error(kind, words: str, call) -> None:
    try:
        call()
    except kind as e:
        assert words in str(e), f"the {kind.__name__} says {str(e)!r}, not {words!r}"
        return
    raise AssertionError(f"no {kind.__name__} ({words!r})")


def case_bad_input(args) -> None:
    """Bad input is a clear Python error naming the cause, never a crash."""
    expect_error(ValueError, "no-such.toml", lambda: grasp_env.make(config=args.out + "/no-such.toml"))
    expect_error(ValueError, "seed_purpose", lambda: grasp_env.make(config=args.config, seed_purpose="testing"))
    expect_error(ValueError, "render_mode", lambda: grasp_env.make(config=args.config, render_mode="human"))
    expect_error(ValueError, "num_envs = 0", lambda: grasp_env.make_vec(args.config, 0))
    env = grasp_env.make(config=args.config)
    env.reset(seed=3)
    expect_error(ValueError, "shape", lambda: env.step([0.1, 0.2, 0.3]))
    expect_error(ValueError, "episode_seed", lambda: env.reset(options={"episode": 1}))
    expect_error(RuntimeError, "render_mode", lambda: env.unwrapped.save_gif(args.out + "/x.gif"))
    # A non-finite action ends the episode as the actors end it: truncated, counted.
    _, _, terminated, truncated, info = env.step([float("nan"), 0.0])
    assert truncated and not terminated and info["outcome"] == "invalid_action", info
    expect_error(RuntimeError, "reset() first", lambda: env.step([0.0, 0.0]))
    envs = grasp_env.make_vec(args.config, 2)
    envs.reset(seed=1)
    expect_error(ValueError, "reshape", lambda: envs.step(np.zeros(3)))


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("case")
    parser.add_argument("--config", required=True)
    parser.add_argument("--trace")
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--out", default=".")
    args = parser.parse_args()
    case = globals().get("case_" + args.case)
    if case is None:
        print(f"no case {args.case!r}", file=sys.stderr)
        return 2
    case(args)
    print(f"ok {args.case}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
