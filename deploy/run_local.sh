#!/usr/bin/env bash
# The README's main command: a distributed training run on this machine.
#
#   deploy/run_local.sh [--actors N] [--config FILE] [--run-dir DIR] [--iterations N] [--seed N] [--resume]
#
# Builds the release binaries on first use (deploy/env.sh provides CPU
# libtorch), starts one learner and N actors (default 2) on a fresh run id
# (so a fresh iceoryx2 prefix), logs each process to DIR/logs/, and shows one
# progress line per iteration: a live line on a terminal, plain lines
# otherwise. At the end DIR/summary.json holds the result. Ctrl-C stops every
# process and removes the run's shared memory. The exit status is the learner's.
#
# Defaults: --config assets/config/fast.toml, --run-dir runs/<time>; --seed N
# replaces the config's ppo.seed and training.actor_seed.
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=run_local.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

actors=2
config="$repo/assets/config/fast.toml"
run_dir=""
iterations=""
seed=""
resume=0
usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --actors) actors="${2:?--actors needs a number}"; shift 2 ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --run-dir) run_dir="${2:?--run-dir needs a folder}"; shift 2 ;;
    --iterations) iterations="${2:?--iterations needs a number}"; shift 2 ;;
    --seed) seed="${2:?--seed needs a number}"; shift 2 ;;
    --resume) resume=1; shift ;;
    -h|--help) usage ;;
    *) echo "run_local.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
grasp_positive_int --actors "$actors"
config="$(grasp_config_path "$config")"
[ -z "$seed" ] || grasp_non_negative_int --seed "$seed"
if [ -z "$run_dir" ]; then run_dir="$repo/runs/$(date -u +%Y%m%d-%H%M%S)"; fi
mkdir -p "$run_dir/logs"
run_dir="$(cd "$run_dir" && pwd)"

bin="$(grasp_bin_dir "$repo")"

# A fresh run id: the learner and the actors share it; it is the iceoryx2 prefix's tail.
run_id="local-$(date -u +%H%M%S)-$$"
prefix="$(grasp_iceoryx2_prefix "$config")"
learner_args=(train --config "$config" --run-dir "$run_dir" --run-id "$run_id" --progress text)
[ -n "$iterations" ] && learner_args+=(--iterations "$iterations")
[ -n "$seed" ] && learner_args+=(--seed "$seed")
[ "$resume" = 1 ] && learner_args+=(--resume)
actor_seed_args=()
[ -n "$seed" ] && actor_seed_args=(--seed "$seed")

pids=()
learner_pid=""
cleanup() {
  trap - INT TERM EXIT
  local all=("${pids[@]}" $learner_pid) pid i
  for pid in "${all[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  # Give them 10 s to end cleanly, then kill what is left.
  for ((i = 0; i < 100; i++)); do
    local alive=0
    for pid in "${all[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for pid in "${all[@]}"; do kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  # Every process ended cleanly or was killed: remove whatever of this run is left.
  grasp_remove_run_files "$prefix" "$run_id"
}
interrupted() { echo >&2; echo "run_local.sh: interrupted; stopping every process" >&2; cleanup; exit 130; }
trap interrupted INT TERM
trap cleanup EXIT

echo "run_local.sh: run $run_id, $actors actors, config $config, logs in $run_dir/logs/" >&2
"$bin/learner" --log-format json "${learner_args[@]}" >"$run_dir/logs/progress.txt" 2>"$run_dir/logs/learner.log" &
learner_pid=$!
for ((i = 0; i < actors; i++)); do
  "$bin/actor" --log-format json run --config "$config" --run-id "$run_id" --actor-id "$i" "${actor_seed_args[@]}" \
    >"$run_dir/logs/actor-$i.json" 2>"$run_dir/logs/actor-$i.log" &
  pids+=($!)
done

# One progress line per iteration, from the learner's standard output.
live=0; [ -t 1 ] && live=1
tail -n +1 -f --pid="$learner_pid" "$run_dir/logs/progress.txt" 2>/dev/null | while IFS= read -r line; do
  if [ "$live" = 1 ]; then printf '\r\033[K%s' "$line"; else printf '%s\n' "$line"; fi
done &
tail_pid=$!
status=0
wait "$learner_pid" || status=$?
wait "$tail_pid" 2>/dev/null || true
[ "$live" = 1 ] && echo
learner_pid=""
for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
pids=()
if [ -f "$run_dir/summary.json" ]; then cat "$run_dir/summary.json"; fi
if [ "$status" != 0 ]; then echo "run_local.sh: the learner exited with status $status; see $run_dir/logs/learner.log" >&2; fi
exit "$status"
