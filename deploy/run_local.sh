#!/usr/bin/env bash
# The README's main command: a distributed training run on this machine.
#
#   deploy/run_local.sh [--actors N] [--config FILE] [--run-dir DIR] [--iterations N] [--seed N]
#                       [--solver-iterations N] [--resume] [--bin DIR]
#
# Builds the release binaries on first use (deploy/env.sh provides CPU
# libtorch), starts one learner and N actors (default 2) on a fresh run id
# (so a fresh iceoryx2 prefix), logs each process to DIR/logs/, and shows one
# progress line per iteration: a live line on a terminal, plain lines
# otherwise. At the end DIR/summary.json holds the result. The exit status
# is the learner's.
#
# Defaults: --config assets/config/fast.toml, --run-dir runs/<time>; --seed N
# replaces the config's ppo.seed and training.actor_seed; --solver-iterations
# N replaces physics.solver_iterations in the actors and in the run's record
# (give it again with --resume: the actors do not read the record); --bin DIR takes the
# learner and actor binaries from DIR instead of building release ones.
#
# While the learner runs, an actor that ends with any status but 0 (killed,
# crashed, or 3: no learner) is started again with the same id, as the
# systemd units do: after 1 s, then 2, 4, ... up to 30 s; the wait is 1 s
# again once an actor ran 60 s. Each restart is logged on stderr and in the
# actor's log. Ctrl-C, SIGTERM or a lost terminal stop every process cleanly
# and remove the run's shared memory; if this script is killed, the learner
# and actors get SIGTERM (--exit-with-parent) and stop cleanly by themselves.
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=run_local.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

# The restart backoff (s), as the systemd units' RestartSec does it.
restart_first_s=1
restart_max_s=30
restart_reset_after_s=60

actors=2
config="$repo/assets/config/fast.toml"
run_dir="" iterations="" seed="" bin="" solver_iterations=""
resume=0
grasp_own_flag() {
  case "$1" in
    --resume) resume=1 ;;
    --solver-iterations)
      [ $# -ge 2 ] || grasp_bad_usage "$1 needs a value"
      grasp_positive_int "$1" "$2"
      solver_iterations="$2"
      grasp_used=2
      ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--actors --config --run-dir --iterations --seed --bin" "$@"
grasp_check_flags
grasp_setup_run local

learner_args=(--progress text)
[ -n "$iterations" ] && learner_args+=(--iterations "$iterations")
[ -n "$seed" ] && learner_args+=(--seed "$seed")
[ "$resume" = 1 ] && learner_args+=(--resume)
actor_args=()
[ -n "$seed" ] && actor_args=(--seed "$seed")
if [ -n "$solver_iterations" ]; then
  learner_args+=(--solver-iterations "$solver_iterations")
  actor_args+=(--solver-iterations "$solver_iterations")
fi

echo "$grasp_script: run $run_id, $actors actors, config $config, logs in $logs/" >&2
# This invocation's logs: the restarts of its actors append to them.
: >"$logs/progress.txt"
: >"$logs/learner.log"
grasp_start_learner "${learner_args[@]}"
for ((i = 0; i < actors; i++)); do
  : >"$logs/actor-$i.json"
  : >"$logs/actor-$i.log"
  grasp_start_actor "$i" "" "${actor_args[@]}"
done

# One progress line per iteration, from the learner's standard output.
live=0
[ -t 1 ] && live=1
exec 3<"$logs/progress.txt"
partial=""
show_progress() {
  local line
  while IFS= read -r line <&3; do
    line="$partial$line"
    partial=""
    if [ "$live" = 1 ]; then printf '\r\033[K%s' "$line"; else printf '%s\n' "$line"; fi
  done
  partial+="$line"  # a line still being written
}

# log_restart ID MESSAGE: on stderr and, as a JSON line like the actor's own, in its log.
log_restart() {
  [ "$live" = 1 ] && echo >&2
  echo "$grasp_script: $2" >&2
  printf '{"timestamp":"%s","level":"WARN","target":"run_local.sh","actor_id":%s,"message":"%s"}\n' \
    "$(date -u +%Y-%m-%dT%H:%M:%S.%6NZ)" "$1" "$2" >>"$logs/actor-$1.log"
}

# Per actor: the restart's due time (ms; empty when it runs or ended with
# status 0), the next backoff (s), and whether it ended for good.
declare -a restart_due_ms=() backoff_s=() ended=()
supervise_actors() {
  local i status ran_s
  grasp_clock_ms
  for ((i = 0; i < actors; i++)); do
    [ -n "${ended[i]:-}" ] && continue
    if [ -n "${restart_due_ms[i]:-}" ]; then
      if [ "$grasp_now_ms" -ge "${restart_due_ms[i]}" ]; then
        restart_due_ms[i]=""
        grasp_start_actor "$i" "" "${actor_args[@]}"
        log_restart "$i" "actor $i restarted (pid ${grasp_actor_pid[i]})"
      fi
      continue
    fi
    grasp_alive "${grasp_actor_pid[i]}" && continue
    status=0
    wait "${grasp_actor_pid[i]}" 2>/dev/null || status=$?  # no "Killed" job notice
    if [ "$status" = 0 ]; then
      ended[i]=1
      continue
    fi
    ran_s=$(((grasp_now_ms - grasp_actor_started_ms[i]) / 1000))
    [ "$ran_s" -ge "$restart_reset_after_s" ] && backoff_s[i]=$restart_first_s
    local wait_s="${backoff_s[i]:-$restart_first_s}"
    restart_due_ms[i]=$((grasp_now_ms + wait_s * 1000))
    backoff_s[i]=$((wait_s * 2 > restart_max_s ? restart_max_s : wait_s * 2))
    log_restart "$i" "actor $i (pid ${grasp_actor_pid[i]}) exited with status $status after $ran_s s; restarting it in $wait_s s"
  done
}

while grasp_alive "$grasp_learner_pid"; do
  show_progress
  supervise_actors
  sleep 0.2
done
status=0
wait "$grasp_learner_pid" || status=$?
show_progress
[ -n "$partial" ] && { printf '%s' "$partial"; partial=""; }
[ "$live" = 1 ] && echo
exec 3<&-
# A learner that ended normally (0, or 130 on SIGTERM) told the actors to
# stop; any still running then (one restarted too late to hear it), or
# after a failed learner, gets SIGTERM from the exit trap.
if [ "$status" = 0 ] || [ "$status" = 130 ]; then
  grasp_wait_for 10 "${grasp_actor_pid[@]}" || echo "$grasp_script: stopping the actors the learner did not stop" >&2
fi
if [ -f "$run_dir/summary.json" ]; then cat "$run_dir/summary.json"; fi
if [ "$status" != 0 ]; then echo "$grasp_script: the learner exited with status $status; see $logs/learner.log" >&2; fi
exit "$status"
