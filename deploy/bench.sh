#!/usr/bin/env bash
# Benchmarks that print numbers, one JSON object per line:
#   {"name": ..., "value": ..., "unit": ...}
# deploy/bench.sh            every line
# deploy/bench.sh NAME...    only the named lines (and only the groups that make them)
# Builds what it needs (release) first. Speed targets are checked here, never
# by timed tests.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck source=deploy/env.sh
source deploy/env.sh

config="${GRASP_BENCH_CONFIG:-assets/config/report.toml}"
bin="${CARGO_TARGET_DIR:-target}/release"

# Each group: the lines it prints, and the command that prints them.
declare -A group_lines=(
  [sim]="physics_step_us control_step_us env_steps_per_s mujoco_physics_step_us"
  [ppo]="ppo_iteration_ms ppo_samples_per_s"
  [ipc]="ipc_batch_latency_us_p50 ipc_batch_latency_us_p99 uds_batch_latency_us_p50 wakeup_floor_us_p50 ipc_weights_1mib_us_p50 uds_weights_1mib_us_p50"
  [train]="train_env_steps_per_s"
  [remote]="remote_batch_latency_ms_p50 remote_batches_per_s"
  [scale]="train_env_steps_per_s_1_actor train_env_steps_per_s_3_actors ppo_update_ms_1024_samples_1_threads ppo_update_ms_1024_samples_2_threads ppo_update_ms_4096_samples_1_threads ppo_update_ms_4096_samples_2_threads ppo_update_ms_16384_samples_1_threads ppo_update_ms_16384_samples_2_threads"
)
group_order=(sim ppo ipc train remote scale)
group_command() {
  case "$1" in
    sim) sim_bench ;;
    ppo) "$bin/learner" bench --config "$config" ;;
    ipc) "$bin/ipc-bench" ;;
    train) train_bench 2 train_env_steps_per_s ;;
    remote) remote_bench ;;
    scale)
      train_bench 1 train_env_steps_per_s_1_actor
      train_bench 3 train_env_steps_per_s_3_actors
      "$bin/learner" bench --scaling --config assets/config/robust.toml
      ;;
  esac
}

# sim_bench: actor bench's lines, then mujoco_physics_step_us: MuJoCo
# stepping the same scene (deploy/peer/mujoco_step.py, from the same
# config) from the state actor bench measured in (--hold-state). MuJoCo that
# cannot be installed fails the line (exit 1), with deploy/peer/mujoco.sh's
# reason on stderr.
sim_bench() {
  local dir site
  dir="$(mktemp -d)"
  "$bin/actor" bench --config "$config" --hold-state "$dir/hold.json"
  if ! site="$(deploy/peer/mujoco.sh)"; then
    echo "bench.sh: mujoco_physics_step_us: cannot install MuJoCo (deploy/peer/mujoco.sh above says why; it needs python3 3.11 to 3.14 with pip, and PyPI)" >&2
    rm -rf "$dir"
    exit 1
  fi
  PYTHONPATH="$site" python3 -S deploy/peer/mujoco_step.py --config "$config" --hold-state "$dir/hold.json"
  rm -rf "$dir"
}

# train_bench ACTORS NAME: the line NAME (train_env_steps_per_s for 2
# actors; _1_actor, _3_actors in the scale group): deploy/run_local.sh with
# ACTORS actors on the fast preset for a fixed 20 iterations; env steps
# trained on / the learner's iteration time (collect + update + publish; the
# periodic evaluations are not counted). Where the time went goes to
# stderr. A failed training run fails the benchmark (exit 1, the learner's
# log tail on stderr, the run kept for a look): no number comes from it.
train_bench() {
  local actors="$1" name="$2" dir status=0
  dir="$(mktemp -d)"
  deploy/run_local.sh --bin "$bin" --actors "$actors" --config assets/config/fast.toml --iterations 20 \
    --run-dir "$dir/run" >/dev/null 2>"$dir/run_local.err" || status=$?
  if [ "$status" != 0 ]; then
    {
      echo "bench.sh: train: deploy/run_local.sh failed with status $status:"
      cat "$dir/run_local.err"
      echo "bench.sh: train: the last lines of the learner's log ($dir/run/logs/learner.log, kept):"
      tail -n 20 "$dir/run/logs/learner.log" 2>/dev/null || true
    } >&2
    exit 1
  fi
  # metrics.jsonl and the actors' reports, read as JSON.
  python3 - "$dir/run" "$name" <<'PY'
import json, sys, pathlib
run, name = pathlib.Path(sys.argv[1]), sys.argv[2]
m = [json.loads(l) for l in (run / "metrics.jsonl").read_text().splitlines() if l.strip()]
if not m:
    sys.exit(f"bench.sh: train: {run}/metrics.jsonl records no iteration")
steps = sum(x["samples"] for x in m)
t = {k: sum(x["time"][k] for x in m) for k in ("collect_s", "update_s", "iteration_s")}
print(json.dumps({"name": name, "value": round(steps / t["iteration_s"], 1), "unit": "steps/s"}))
actors = []
for f in sorted((run / "logs").glob("actor-*.json")):
    lines = [json.loads(l) for l in f.read_text().splitlines() if l.strip().startswith("{")]
    if lines:
        actors.append(lines[-1])
print(f"train bench ({name}): {len(m)} iterations, {steps} steps; learner: collect {t['collect_s']:.1f} s "
      f"(waiting for the actors), update {t['update_s']:.1f} s, of {t['iteration_s']:.1f} s", file=sys.stderr)
for i, a in enumerate(actors):
    print(f"train bench: actor {i}: stepping {a['collect_s']:.1f} s, evaluating {a['eval_s']:.1f} s, "
          f"waiting {a['wait_s']:.1f} s", file=sys.stderr)
PY
  rm -rf "$dir"
}

# remote_bench: deploy/two_hosts.sh (root; two namespaced hosts, one actor
# each, the fast preset, 20 iterations): remote_batch_latency_ms_p50, a
# 256-transition batch from host B's actor to the learner on host A (from
# the actor's send to the learner's receive, both tunnels' polls included),
# and remote_batches_per_s, host B's batches used per second of the
# learner's iteration time. A failed run fails the benchmark (exit 1).
remote_bench() {
  local dir status=0
  dir="$(mktemp -d)"
  deploy/two_hosts.sh --bin "$bin" --config assets/config/fast.toml --iterations 20 --run-dir "$dir/run" \
    >"$dir/two_hosts.out" 2>"$dir/two_hosts.err" || status=$?
  if [ "$status" != 0 ]; then
    { echo "bench.sh: remote: deploy/two_hosts.sh failed with status $status (run kept in $dir):"; cat "$dir/two_hosts.out" "$dir/two_hosts.err"; } >&2
    exit 1
  fi
  python3 - "$dir/run" <<'PY'
import json, statistics, sys, pathlib
run = pathlib.Path(sys.argv[1])
m = [json.loads(l) for l in (run / "metrics.jsonl").read_text().splitlines() if l.strip()]
batches = [b for l in (run / "batches.jsonl").read_text().splitlines() if l.strip() for b in json.loads(l)["batches"]]
remote = [b for b in batches if b["host"] == "host-b"]
if not remote:
    sys.exit("bench.sh: remote: no batch of host B's was used")
seconds = sum(x["time"]["iteration_s"] for x in m)
print(json.dumps({"name": "remote_batch_latency_ms_p50", "value": round(statistics.median(b["latency_ms"] for b in remote), 2), "unit": "ms"}))
print(json.dumps({"name": "remote_batches_per_s", "value": round(len(remote) / seconds, 2), "unit": "batches/s"}))
print(f"remote bench: {len(m)} iterations in {seconds:.1f} s; {len(remote)} of {len(batches)} batches from host B", file=sys.stderr)
PY
  rm -rf "$dir"
}

# only_wanted NAME...: the benchmark lines (JSON) on stdin whose name is one of NAME...
only_wanted() {
  python3 -c '
import json, sys
wanted = set(sys.argv[1:])
for line in sys.stdin:
    if json.loads(line)["name"] in wanted:
        print(line, end="", flush=True)
' "$@"
}

wanted=("$@")
known=" "
for g in "${group_order[@]}"; do known+="${group_lines[$g]} "; done
for name in "${wanted[@]}"; do
  case "$known" in
    *" $name "*) ;;
    *) echo "bench.sh: unknown benchmark line '$name'; known:$known" >&2; exit 2 ;;
  esac
done

selected=()
for g in "${group_order[@]}"; do
  if [ ${#wanted[@]} -eq 0 ]; then selected+=("$g"); continue; fi
  for name in "${wanted[@]}"; do
    case " ${group_lines[$g]} " in *" $name "*) selected+=("$g"); break ;; esac
  done
done

cargo build --release --locked --bins >&2

for g in "${selected[@]}"; do
  if [ ${#wanted[@]} -eq 0 ]; then
    group_command "$g"
  else
    group_command "$g" | only_wanted "${wanted[@]}"
  fi
done
