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
# Every number is printed as a `key value` line (tests/tests/chaos.rs asserts
# each); the last line is `chaos ok` or `chaos FAILED: why`, the exit status
# 0 or 1. The checks, with their lines:
# - the learner ends with status 0 (learner_exit_status) and stops every
#   actor (actors_stopped_by_learner, of actors);
# - `learner verify-run` passes: no gap or repeat of iterations in
#   metrics.jsonl, no batch used twice or in part, every checkpoint loads and
#   agrees (its lines: iterations, actor_ports, ..., stop_reason,
#   final_eval_success_rate, resumes, iterations_redone_max);
# - the run reached its target: stop_reason target_reached (an evaluation
#   reached training.target_success_rate; with --short, max_iterations will do);
# - the learner was resumed once per kill (resumes = learner_kills) and lost
#   at most one checkpoint interval (iterations_redone_max <=
#   checkpoint_every_iterations);
# - the actors lived through the learner's death, waiting
#   (actors_alive_while_learner_dead, of actors; their CPU use then in
#   waiting_actor_cpu_percent_max), and rejoined the resumed learner
#   (actors_rejoined_resumed_learner >= 1);
# - restarted actors got the newest weights (rejoin_count >= 1, rejoin_ms_*);
# - nothing of the run is left in /dev/shm (shm_files_left 0).
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=chaos.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

short=0
actors=2
config="$repo/assets/config/fast.toml"
run_dir="" iterations="" bin=""
seed=$$
grasp_own_flag() {
  case "$1" in
    --short) short=1 ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--actors --config --run-dir --iterations --seed --bin" "$@"
grasp_check_flags
grasp_setup_run chaos chaos-
RANDOM=$seed

checkpoint_every="$(grasp_config_get ppo.run.checkpoint_every_iterations)"
total="${iterations:-$(grasp_config_get ppo.total_iterations)}"
clock_ticks_per_s="$(getconf CLK_TCK)"
if [ "$short" = 1 ]; then min_pause=10; max_pause=30; else min_pause=40; max_pause=120; fi  # tenths of a second
learner_args=(--progress json)
[ -n "$iterations" ] && learner_args+=(--iterations "$iterations")

declare -a actor_starts=()
# start_actor ID: a new process of actor ID; its report and log in logs/actor-ID.K.{json,log}, K = its start.
start_actor() {
  local k="${actor_starts[$1]:-0}"
  grasp_start_actor "$1" "actor-$1.$k"
  actor_starts[$1]=$((k + 1))
}
# progress KEY: the run's `learner run-progress` value KEY (iterations, checkpoints, ...).
progress() { "$bin/learner" run-progress --run-dir "$run_dir" | grasp_value_of "$1"; }
recorded() { progress iterations; }
pause() { local t=$((min_pause + RANDOM % (max_pause - min_pause + 1))); sleep "$((t / 10)).$((t % 10))"; }
fail() { echo "chaos FAILED: $*"; exit 1; }

echo "chaos.sh: run $run_id, $actors actors, config $config, $total iterations, seed $seed, logs in $logs" >&2
grasp_start_learner "${learner_args[@]}"
for ((i = 0; i < actors; i++)); do start_actor "$i"; done

# The learner dies once, after a checkpoint: at 30-60 % of a short run;
# between iterations 12 and 30 of a full one, before fast.toml reaches its target.
if [ "$short" = 1 ]; then
  learner_kill_at=$(((total * 3 + RANDOM % (total * 3 + 1)) / 10))
else
  learner_kill_at=$((12 + RANDOM % 19))
fi
[ "$learner_kill_at" -lt 2 ] && learner_kill_at=2
actor_kills=0 learner_kills=0 waiting_cpu_max=0.0 alive_while_dead=-
while grasp_alive "$grasp_learner_pid"; do
  pause
  grasp_alive "$grasp_learner_pid" || break
  done_now=$(recorded)
  [ "$done_now" -ge "$total" ] && break  # the final evaluation: let it end
  # No kill in the last two iterations: an actor restarted there can join
  # after the learner has sent its stop and ended, and then waits for a
  # learner that never comes (seen once: a kill at iteration 39 of 40).
  [ "$done_now" -ge $((total - 2)) ] && continue
  if [ "$learner_kills" = 0 ] && [ "$done_now" -ge "$learner_kill_at" ] && [ "$(progress checkpoints)" -gt 0 ]; then
    # The learner may have ended just now (its last iteration): then there
    # is nothing to kill, and the loop ends on its own.
    kill -KILL "$grasp_learner_pid" 2>/dev/null || { echo "chaos.sh: the learner ended before its kill" >&2; break; }
    wait "$grasp_learner_pid" 2>/dev/null || true
    learner_kills=1
    echo "chaos.sh: kill -9 learner at iteration $(recorded)" >&2
    sleep 1
    declare -a ticks=()
    for ((i = 0; i < actors; i++)); do ticks[i]=$(grasp_cpu_ticks "${grasp_actor_pid[i]}"); done
    sleep 2
    alive_while_dead=0
    for ((i = 0; i < actors; i++)); do
      grasp_alive "${grasp_actor_pid[i]}" && alive_while_dead=$((alive_while_dead + 1))
      used=$(($(grasp_cpu_ticks "${grasp_actor_pid[i]}") - ticks[i]))  # over 2 s
      waiting_cpu_max=$(awk -v u="$used" -v hz="$clock_ticks_per_s" -v m="$waiting_cpu_max" \
        'BEGIN { p = 100 * u / hz / 2; printf "%.1f", (p > m ? p : m) }')
    done
    grasp_start_learner "${learner_args[@]}" --resume
    echo "chaos.sh: learner restarted with --resume" >&2
  else
    i=$((RANDOM % actors))
    kill -KILL "${grasp_actor_pid[i]}" 2>/dev/null || true
    wait "${grasp_actor_pid[i]}" 2>/dev/null || true
    actor_kills=$((actor_kills + 1))
    echo "chaos.sh: kill -9 actor $i at iteration $done_now" >&2
    sleep "0.$((RANDOM % 10))"
    start_actor "$i"
  fi
done
status=0
wait "$grasp_learner_pid" || status=$?
grasp_wait_for 60 "${grasp_actor_pid[@]}" || true
shm_left=$(grasp_shm_count)

grasp_report actors "$actors"
grasp_report actor_kills "$actor_kills"
grasp_report learner_kills "$learner_kills"
grasp_report learner_exit_status "$status"
grasp_report checkpoint_every_iterations "$checkpoint_every"
grasp_report actors_alive_while_learner_dead "$alive_while_dead"
grasp_report waiting_actor_cpu_percent_max "$waiting_cpu_max"
# From each actor process's log and report, as `actor process-log` reads
# them: who was stopped by the learner (the report of each actor's last
# process), who saw a restarted learner's weights, and how soon restarted
# actors had the newest weights.
stopped=0 rejoined=0 rejoin_count=0 rejoin_ms_max=0 rejoin_ms_sum=0
for ((i = 0; i < actors; i++)); do
  saw_restarted=0
  starts="${actor_starts[$i]:-0}"
  for ((k = 0; k < starts; k++)); do
    declare -A p=()
    while read -r key value; do p[$key]="$value"; done < <("$bin/actor" process-log \
      --log "$logs/actor-$i.$k.log" --report "$logs/actor-$i.$k.json")
    [ "${p[restarted_learner_seen]:-}" = true ] && saw_restarted=1
    # The first processes waited for the learner's start: only restarts count.
    if [ "$k" -gt 0 ] && [ "${p[first_weights_after_ms]:-none}" != none ]; then
      rejoin_count=$((rejoin_count + 1))
      rejoin_ms_sum=$(awk -v a="$rejoin_ms_sum" -v b="${p[first_weights_after_ms]}" 'BEGIN { printf "%.1f", a + b }')
      rejoin_ms_max=$(awk -v a="$rejoin_ms_max" -v b="${p[first_weights_after_ms]}" 'BEGIN { printf "%.1f", (b > a ? b : a) }')
    fi
    if [ "$k" = $((starts - 1)) ] && [ "${p[end]:-}" = stopped ]; then stopped=$((stopped + 1)); fi
    unset p
  done
  rejoined=$((rejoined + saw_restarted))
done
grasp_report actors_stopped_by_learner "$stopped"
grasp_report actors_rejoined_resumed_learner "$rejoined"
grasp_report rejoin_count "$rejoin_count"
grasp_report rejoin_ms_max "$rejoin_ms_max"
grasp_report rejoin_ms_mean "$(awk -v s="$rejoin_ms_sum" -v n="$rejoin_count" 'BEGIN { printf "%.1f", (n > 0 ? s / n : 0) }')"
grasp_report shm_files_left "$shm_left"
# The run's own results (stop reason, resumes, iterations redone) come from verify-run.
grasp_verify_run || fail "verify-run found the run inconsistent (see above)"

result() { echo "${grasp_result[$1]}"; }
[ "$status" = 0 ] || fail "the learner exited with status $status (see $logs/learner.log)"
[ "$(result actors_stopped_by_learner)" = "$actors" ] ||
  fail "not every actor was stopped by the learner (see $logs/actor-*.log)"
case "$(result stop_reason)" in
  target_reached) ;;
  max_iterations) [ "$short" = 1 ] || fail "the run never reached its target" ;;
  *) fail "the run stopped with '$(result stop_reason)'" ;;
esac
if [ "$learner_kills" = 1 ]; then
  [ "$(result resumes)" = 1 ] || fail "the learner was killed once but resumed $(result resumes) times"
  [ "$(result iterations_redone_max)" -le "$checkpoint_every" ] ||
    fail "the learner's restart lost $(result iterations_redone_max) iterations (more than $checkpoint_every)"
  [ "$alive_while_dead" = "$actors" ] || fail "an actor exited while the learner was dead"
  [ "$(result actors_rejoined_resumed_learner)" -ge 1 ] || fail "no actor rejoined the resumed learner"
fi
[ "$(result rejoin_count)" -ge 1 ] || fail "no restarted actor got weights (see $logs/actor-*.log)"
[ "$shm_left" = 0 ] || fail "$shm_left shared-memory files of the run are left in /dev/shm"
echo "chaos ok"
