#!/usr/bin/env bash
# A training run under fire: kills random actors, and the learner once, with
# kill -9 at random moments, restarts them (the learner with --resume), and
# checks at the end that the run still did its job and holds together.
#
#   deploy/chaos.sh [--short] [--actors N] [--config FILE] [--run-dir DIR]
#                   [--iterations N] [--seed S] [--bin DIR]
#
# Default: assets/config/fast.toml, 2 actors, the config's iterations, a kill
# every 4-12 s, the learner's between iterations 12 and 30. --short (what the
# tests run): a kill every 1-3 s, the learner's at 30-60 % of the config's own
# iterations (pass a small config). --bin takes the learner and actor
# binaries from DIR instead of building release ones.
#
# Checks (each printed as a `key value` line; the last line is
# `chaos ok` or `chaos FAILED: why`, and the exit status 0 or 1):
# - the learner ends with status 0 and every actor is stopped by it;
# - the run reached its target: summary.json says target_reached (an
#   evaluation reached training.target_success_rate; with --short,
#   max_iterations will do); final_eval's success rate is printed;
# - `learner verify-run`: no gap or repeat of iterations in metrics.jsonl,
#   no batch used twice or in part, every checkpoint loads and agrees;
# - the learner's restart lost at most one checkpoint interval;
# - the actors lived through the learner's death, waiting (their CPU use
#   while it was dead is printed), and rejoined the resumed learner;
# - restarted actors got the newest weights (time to rejoin printed);
# - nothing of the run is left in /dev/shm.
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=chaos.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

short=0
actors=2
config="$repo/assets/config/fast.toml"
run_dir=""
iterations=""
seed=$$
bin=""
usage() { sed -n '2,27p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --short) short=1; shift ;;
    --actors) actors="${2:?--actors needs a number}"; shift 2 ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --run-dir) run_dir="${2:?--run-dir needs a folder}"; shift 2 ;;
    --iterations) iterations="${2:?--iterations needs a number}"; shift 2 ;;
    --seed) seed="${2:?--seed needs a number}"; shift 2 ;;
    --bin) bin="${2:?--bin needs a folder}"; shift 2 ;;
    -h|--help) usage ;;
    *) echo "chaos.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
grasp_positive_int --actors "$actors"
grasp_non_negative_int --seed "$seed"
config="$(grasp_config_path "$config")"
if [ -z "$run_dir" ]; then run_dir="$repo/runs/chaos-$(date -u +%Y%m%d-%H%M%S)"; fi
mkdir -p "$run_dir/logs"
run_dir="$(cd "$run_dir" && pwd)"
logs="$run_dir/logs"
RANDOM=$seed

bin="$(grasp_bin_dir "$repo" "$bin")"

value_of() { sed -n "s/^$1 *= *\\([^ #]*\\).*/\\1/p" "$config" | head -1; }
prefix="$(grasp_iceoryx2_prefix "$config")"
checkpoint_every="$(value_of checkpoint_every_iterations)"
run_id="chaos-$(date -u +%H%M%S)-$$"
if [ "$short" = 1 ]; then min_pause=10; max_pause=30; else min_pause=40; max_pause=120; fi  # tenths of a second
total="${iterations:-$(value_of total_iterations)}"
learner_args=(--log-format json train --config "$config" --run-dir "$run_dir" --run-id "$run_id" --progress json)
[ -n "$iterations" ] && learner_args+=(--iterations "$iterations")

declare -a actor_pid actor_starts
learner_pid=""
cleanup() {
  trap - INT TERM EXIT
  local pid
  for pid in "${actor_pid[@]}" $learner_pid; do kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  grasp_remove_run_files "$prefix" "$run_id"
}
trap 'echo "chaos.sh: interrupted" >&2; cleanup; exit 130' INT TERM
trap cleanup EXIT

start_learner() {
  "$bin/learner" "${learner_args[@]}" "$@" >>"$logs/progress.txt" 2>>"$logs/learner.log" &
  learner_pid=$!
}
start_actor() {
  local i=$1 k=${actor_starts[$1]:-0}
  "$bin/actor" --log-format json run --config "$config" --run-id "$run_id" --actor-id "$i" \
    >"$logs/actor-$i.$k.json" 2>"$logs/actor-$i.$k.log" &
  actor_pid[$i]=$!
  actor_starts[$i]=$((k + 1))
}
recorded() { if [ -f "$run_dir/metrics.jsonl" ]; then wc -l <"$run_dir/metrics.jsonl"; else echo 0; fi; }
cpu_ticks() { awk '{print $14 + $15}' "/proc/$1/stat" 2>/dev/null || echo 0; }
pause() { local t=$((min_pause + RANDOM % (max_pause - min_pause + 1))); sleep "$((t / 10)).$((t % 10))"; }
fail() { echo "chaos FAILED: $*"; exit 1; }

echo "chaos.sh: run $run_id, $actors actors, config $config, $total iterations, seed $seed, logs in $logs" >&2
start_learner
for ((i = 0; i < actors; i++)); do start_actor "$i"; done

# The learner dies once, after a checkpoint: at 30-60 % of a short run;
# between iterations 12 and 30 of a full one, before fast.toml reaches its target.
if [ "$short" = 1 ]; then
  learner_kill_at=$(( (total * 3 + RANDOM % (total * 3 + 1)) / 10 ))
else
  learner_kill_at=$(( 12 + RANDOM % 19 ))
fi
[ "$learner_kill_at" -lt 2 ] && learner_kill_at=2
actor_kills=0 learner_kills=0 lost="" waiting_cpu_max=0 survived=yes
while kill -0 "$learner_pid" 2>/dev/null; do
  pause
  kill -0 "$learner_pid" 2>/dev/null || break
  done_now=$(recorded)
  [ "$done_now" -ge "$total" ] && break  # the final evaluation: let it end
  if [ "$learner_kills" = 0 ] && [ "$done_now" -ge "$learner_kill_at" ] && ls "$run_dir"/checkpoints/*.json >/dev/null 2>&1; then
    kill -KILL "$learner_pid"; wait "$learner_pid" 2>/dev/null || true
    learner_kills=1
    before=$(recorded)
    echo "chaos.sh: kill -9 learner at iteration $before" >&2
    sleep 1
    declare -a ticks=()
    for ((i = 0; i < actors; i++)); do ticks[$i]=$(cpu_ticks "${actor_pid[$i]}"); done
    sleep 2
    for ((i = 0; i < actors; i++)); do
      kill -0 "${actor_pid[$i]}" 2>/dev/null || survived=no
      used=$(( $(cpu_ticks "${actor_pid[$i]}") - ticks[i] ))  # ticks of 1/100 s over 2 s
      waiting_cpu_max=$(awk -v u="$used" -v m="$waiting_cpu_max" 'BEGIN { p = u / 2; printf "%.1f", (p > m ? p : m) }')
    done
    start_learner --resume
    for ((t = 0; t < 600; t++)); do grep -q '"message":"resuming"' "$logs/learner.log" && break; sleep 0.1; done
    from=$(grep '"message":"resuming"' "$logs/learner.log" | tail -1 | sed -n 's/.*"iteration":\([0-9]*\).*/\1/p')
    [ -n "$from" ] || fail "the restarted learner did not resume (see $logs/learner.log)"
    lost=$((before - from))
    echo "chaos.sh: learner resumed from iteration $from" >&2
  else
    i=$((RANDOM % actors))
    kill -KILL "${actor_pid[$i]}" 2>/dev/null || true; wait "${actor_pid[$i]}" 2>/dev/null || true
    actor_kills=$((actor_kills + 1))
    echo "chaos.sh: kill -9 actor $i at iteration $done_now" >&2
    sleep "0.$((RANDOM % 10))"
    start_actor "$i"
  fi
done
status=0
wait "$learner_pid" || status=$?
learner_pid=""
for ((t = 0; t < 600; t++)); do
  alive=0
  for pid in "${actor_pid[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
  [ "$alive" = 0 ] && break
  sleep 0.1
done
actors_stopped=yes
for ((i = 0; i < actors; i++)); do
  k=$((actor_starts[i] - 1))
  grep -q '"end":"stopped"' "$logs/actor-$i.$k.json" 2>/dev/null || actors_stopped=no
done

# Restarted actors' time from start to the newest weights (initial ones wait for the learner's start).
rejoins=$(for f in "$logs"/actor-*.log; do
  case "$f" in *.0.log) continue ;; esac
  sed -n 's/.*"first weights arrived".*"after_start_ms":\([0-9.]*\).*/\1/p' "$f" | head -1
done)
rejoin_count=$(printf '%s\n' "$rejoins" | grep -c . || true)
rejoin_ms_max=$(printf '%s\n' "$rejoins" | awk 'NF { if ($1 > m) m = $1 } END { printf "%.1f", m + 0 }')
rejoin_ms_mean=$(printf '%s\n' "$rejoins" | awk 'NF { s += $1; n++ } END { printf "%.1f", n ? s / n : 0 }')
resumed_rejoined=$(grep -l "a restarted learner's weights arrived" "$logs"/actor-*.log 2>/dev/null | wc -l)
shm_left=$(grasp_shm_count "$prefix" "$run_id")

echo "actor_kills $actor_kills"
echo "learner_kills $learner_kills"
echo "rejoin_count $rejoin_count"
echo "rejoin_ms_max $rejoin_ms_max"
echo "rejoin_ms_mean $rejoin_ms_mean"
echo "learner_restart_lost_iterations ${lost:--}"
echo "checkpoint_every_iterations $checkpoint_every"
echo "waiting_actor_cpu_percent_max $waiting_cpu_max"
echo "actors_rejoined_resumed_learner $resumed_rejoined"
echo "learner_exit_status $status"
echo "shm_files_left $shm_left"

[ "$status" = 0 ] || fail "the learner exited with status $status (see $logs/learner.log)"
[ "$actors_stopped" = yes ] || fail "not every actor was stopped by the learner (see $logs/actor-*.log)"
verify_args=(verify-run --config "$config" --run-dir "$run_dir")
[ -n "$iterations" ] && verify_args+=(--iterations "$iterations")
verify=$("$bin/learner" "${verify_args[@]}" 2>&1) || fail "verify-run: $verify"
printf '%s\n' "$verify"
stop_reason=$(sed -n 's/.*"stop_reason": *"\([a-z_]*\)".*/\1/p' "$run_dir/summary.json")
echo "stop_reason $stop_reason"
case "$stop_reason" in target_reached) ;; max_iterations) [ "$short" = 1 ] || fail "the run never reached its target" ;;
  *) fail "the run stopped with '$stop_reason'" ;; esac
if [ "$short" = 0 ]; then
  final_success=$(tr -d ' \n' <"$run_dir/summary.json" | sed -n 's/.*"final_eval":{[^}]*"success_rate":\([-0-9.e+]*\).*/\1/p')
  echo "final_eval_success_rate $final_success"
fi
if [ "$learner_kills" = 1 ]; then
  [ "$lost" -le "$checkpoint_every" ] || fail "the learner's restart lost $lost iterations (more than $checkpoint_every)"
  [ "$survived" = yes ] || fail "an actor exited while the learner was dead"
  [ "$resumed_rejoined" -ge 1 ] || fail "no actor rejoined the resumed learner"
fi
[ "$shm_left" = 0 ] || fail "$shm_left shared-memory files of the run are left in /dev/shm"
echo "chaos ok"
