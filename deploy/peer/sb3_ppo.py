"""Stable-Baselines3's PPO on grasp's task: a peer's PPO, judged as our learner judges its own.

    PYTHONPATH="$(deploy/python.sh):$(deploy/peer/sb3.sh)" python3 -S deploy/peer/sb3_ppo.py \
        --config assets/config/fast.toml --seed 1 [--envs 2] [--iterations N]

Trains SB3's PPO (CPU) on ``grasp_env`` environments of the config and, as
the learner does (`training` in the config), evaluates the deterministic
policy every ``training.eval_every_iterations`` iterations on the
``training.eval_episodes`` episodes of the evaluation seed set
(``training.eval_seed``: the episodes a training run's stopping evaluations
use); it stops once one reaches ``training.target_success_rate``, ending an
evaluation as soon as it can no longer reach it
(``training.eval_stop_once_target_unreachable``), else after
``ppo.total_iterations``. Then the final evaluation: the
``training.final_eval_episodes`` held-out episodes of the final-evaluation
seed set, which decided nothing. Prints one JSON line (stdout):

    {"name": "peer_sb3_run", "seed": 1, "env_steps_to_target": 71680 or null,
     "wall_s_to_target": ..., "iterations": ..., "env_steps": ..., "evaluations": [...],
     "final_eval_success": ..., "hyper_parameters": {...}}

Hyper-parameters: the config's where SB3 has them (``hyper_parameters`` in
the line says which SB3 argument took which key), SB3's defaults for the
rest. One adaptation: SB3's ``log_std_init`` is one number for every action
entry; the config's ``initial_log_std`` has one per entry (v_y and omega
have limits of 0.3 m/s and 3 rad/s), so the policy's ``log_std`` parameter
is set to it after construction. The environments are SB3's DummyVecEnv
over ``--envs`` (default 2, as deploy/run_local.sh's 2 actors) grasp_env
environments, each stepping on the Python thread; rollouts are
``ppo.samples_per_iteration / envs`` steps each, so an iteration trains on
the same number of samples as ours. Observation and reward normalisation:
SB3's VecNormalize, with the config's clips and epsilon and the discount.

Exit status: 0 after a run (whether it reached the target or not: the line
says), 2 for a config or argument it cannot serve (the message names it).
"""

import argparse
import json
import sys
import time


def fail(message, status=2):
    print(f"sb3_ppo.py: {message}", file=sys.stderr)
    sys.exit(status)


def hyper_parameters(config, envs):
    """SB3 PPO's arguments from the config's [ppo], and where each came from."""
    ppo = config["ppo"]
    samples = ppo["samples_per_iteration"]
    if samples % envs:
        fail(f"ppo.samples_per_iteration = {samples} is not a multiple of --envs {envs}: give an --envs that divides it")
    for key in ("policy_network", "value_network"):
        if ppo[key]["activation"] != "tanh":
            fail(f"ppo.{key}.activation = {ppo[key]['activation']!r}: this peer maps only tanh (nn.Tanh)")
    if ppo["policy_network"]["std_parameterisation"] != "state_independent":
        fail("ppo.policy_network.std_parameterisation: SB3's PPO has a state-independent log-std only")
    if ppo["value_network"].get("privileged_inputs"):
        fail("ppo.value_network.privileged_inputs = true: SB3's critic sees only the observation; use a preset without it")
    if ppo["off_policy_correction"] != "none" or config["training"]["max_policy_lag"] != 0:
        fail("training.max_policy_lag > 0: SB3's PPO is synchronous; use a preset with lag 0")
    step_size = ppo["step_size"]
    mapping = {
        "n_steps": (samples // envs, "ppo.samples_per_iteration / --envs"),
        "batch_size": (ppo["minibatch_size"], "ppo.minibatch_size"),
        "n_epochs": (ppo["epochs_per_iteration"], "ppo.epochs_per_iteration"),
        "learning_rate": (step_size, "ppo.step_size" + (", annealed linearly to 0" if ppo["anneal_step_size"] else "")),
        "gamma": (ppo["discount"], "ppo.discount"),
        "gae_lambda": (ppo["gae_lambda"], "ppo.gae_lambda"),
        "clip_range": (ppo["clip_epsilon"], "ppo.clip_epsilon"),
        "clip_range_vf": (ppo["value_clip_epsilon"] if ppo["clip_value_loss"] else None, "ppo.clip_value_loss"),
        "normalize_advantage": (ppo["normalise_advantages"], "ppo.normalise_advantages"),
        "ent_coef": (ppo["entropy_coefficient"], "ppo.entropy_coefficient"),
        # Ours: value_loss_coefficient x MSE; SB3's: vf_coef x MSE (the same loss).
        "vf_coef": (ppo["value_loss_coefficient"], "ppo.value_loss_coefficient"),
        "max_grad_norm": (ppo["max_gradient_norm"] if ppo["clip_gradient_norm"] else float("inf"), "ppo.max_gradient_norm"),
        "seed": (ppo["seed"], "--seed (ppo.seed)"),
    }
    policy_kwargs = {
        "net_arch": {"pi": list(ppo["policy_network"]["hidden_sizes"]), "vf": list(ppo["value_network"]["hidden_sizes"])},
        "ortho_init": ppo["initialisation"]["orthogonal"],
        # SB3's Adam: eps 1e-5 and betas (0.9, 0.999), as the config's.
        "optimizer_kwargs": {"eps": ppo["adam_epsilon"], "betas": (ppo["adam_beta1"], ppo["adam_beta2"])},
    }
    return mapping, policy_kwargs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="assets/config/fast.toml", help="the preset (default fast.toml)")
    parser.add_argument("--seed", type=int, default=1, help="SB3's seed and the training episodes' base seed (default 1)")
    parser.add_argument("--envs", type=int, default=2, help="environments stepped in turn (default 2)")
    parser.add_argument("--iterations", type=int, help="at most this many iterations (default ppo.total_iterations)")
    parser.add_argument("--short", action="store_true",
                        help="that it runs (deploy/bench.sh --short): 2 iterations, an evaluation of 5 episodes after each, "
                             "a final one of 5; not numbers to quote")
    args = parser.parse_args()
    if args.envs < 1:
        fail(f"--envs {args.envs}: give at least 1")
    if args.iterations is not None and args.iterations < 1:
        fail(f"--iterations {args.iterations}: give at least 1")

    import numpy as np
    import stable_baselines3
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import grasp_env

    try:
        probe = grasp_env.make(args.config)
    except ValueError as e:
        fail(str(e))
    config = probe.config
    probe.close()
    config["ppo"]["seed"] = args.seed
    training = config["training"]
    if training["target_confidence_z"] != 0.0:
        fail(
            f"training.target_confidence_z = {training['target_confidence_z']}: this peer stops on the point "
            "estimate only (a preset with 0, as fast.toml)"
        )
    if training["stop_fixed_scene_frictions"]:
        fail(
            f"training.stop_fixed_scene_frictions = {training['stop_fixed_scene_frictions']}: this peer has no "
            "check of the report's scene before its stop (a preset with [], as fast.toml)"
        )
    if args.short:
        args.iterations = 2
        training.update(eval_every_iterations=1, eval_episodes=5, final_eval_episodes=5)
    mapping, policy_kwargs = hyper_parameters(config, args.envs)
    kwargs = {k: v for k, (v, _) in mapping.items()}
    iterations = args.iterations or config["ppo"]["total_iterations"]
    if config["ppo"]["anneal_step_size"]:
        kwargs["learning_rate"] = lambda remaining, lr=kwargs["learning_rate"]: lr * remaining
    obs_norm, reward_norm = config["ppo"]["observation_normalisation"], config["ppo"]["reward_normalisation"]
    torch.set_num_threads(config["ppo"]["torch_threads"])

    venv = DummyVecEnv([lambda: grasp_env.make(args.config) for _ in range(args.envs)])
    venv = VecNormalize(
        venv,
        norm_obs=obs_norm["enabled"],
        norm_reward=reward_norm["enabled"],
        clip_obs=obs_norm["clip"],
        clip_reward=reward_norm["clip"],
        gamma=config["ppo"]["discount"],
        epsilon=obs_norm["epsilon"],
    )
    model = PPO("MlpPolicy", venv, device="cpu", verbose=0, policy_kwargs=dict(policy_kwargs, activation_fn=torch.nn.Tanh), **kwargs)
    with torch.no_grad():
        model.policy.log_std.copy_(torch.tensor(config["ppo"]["policy_network"]["initial_log_std"], dtype=torch.float32))

    target = training["target_success_rate"]

    def evaluate(seed_purpose, episodes, stop_early):
        """Successes of the deterministic policy on episodes 0..episodes of the set (purpose, eval_seed)."""
        env = grasp_env.make(args.config, seed_purpose=seed_purpose)
        successes = run = 0
        obs, _ = env.reset(seed=training["eval_seed"])
        while run < episodes:
            done = False
            while not done:
                action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
                obs, _, terminated, truncated, info = env.step(action[0])
                done = terminated or truncated
            run += 1
            successes += info["outcome"] == "success"
            if stop_early and successes + (episodes - run) < target * episodes:
                break
            if run < episodes:
                obs, _ = env.reset()
        env.close()
        return successes, run

    class StopAtTarget(BaseCallback):
        """The learner's evaluations: after every eval_every_iterations-th update, on the evaluation seeds."""

        def __init__(self):
            super().__init__()
            self.evaluations, self.reached_at, self.stop = [], None, False
            self.start = time.monotonic()

        def _on_rollout_start(self):
            done = model._n_updates // model.n_epochs  # iterations whose update has run
            if done == 0 or done % training["eval_every_iterations"] or self.reached_at is not None:
                return
            successes, run = evaluate("evaluation", training["eval_episodes"], training["eval_stop_once_target_unreachable"])
            rate = successes / training["eval_episodes"]
            self.evaluations.append({"iteration": done, "successes": successes, "episodes_run": run, "success_rate": rate})
            print(f"sb3_ppo.py: seed {args.seed} iteration {done}: evaluation {successes}/{run}", file=sys.stderr)
            if run == training["eval_episodes"] and rate >= target:
                self.reached_at = (done, model.num_timesteps, time.monotonic() - self.start)
                self.stop = True

        def _on_step(self):
            return not self.stop

    callback = StopAtTarget()
    model.learn(total_timesteps=iterations * config["ppo"]["samples_per_iteration"], callback=callback)
    done = model._n_updates // model.n_epochs
    if callback.reached_at is None and done % training["eval_every_iterations"] == 0:
        callback._on_rollout_start()  # the evaluation after the last update, as the learner's last iteration has
    wall = time.monotonic() - callback.start
    successes, _ = evaluate("final_evaluation", training["final_eval_episodes"], False)
    reached = callback.reached_at
    print(
        json.dumps(
            {
                "name": "peer_sb3_run",
                "config": args.config,
                "seed": args.seed,
                "envs": args.envs,
                "env_steps_to_target": reached[1] if reached else None,
                "iterations_to_target": reached[0] if reached else None,
                "wall_s_to_target": round(reached[2], 2) if reached else None,
                "target_success_rate": target,
                "iterations": done,
                "env_steps": int(model.num_timesteps),
                "wall_s": round(wall, 2),
                "best_eval_success": max((e["success_rate"] for e in callback.evaluations), default=None),
                "evaluations": callback.evaluations,
                "final_eval_success": successes / training["final_eval_episodes"],
                "final_eval_episodes": training["final_eval_episodes"],
                "hyper_parameters": {k: [v if not callable(v) else repr(v), key] for k, (v, key) in mapping.items()},
                "versions": {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__, "numpy": np.__version__},
            }
        )
    )


if __name__ == "__main__":
    main()
