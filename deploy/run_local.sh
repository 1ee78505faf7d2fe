#!/usr/bin/env bash
# The README's main command: a distributed training run on this machine.
#
#   deploy/run_local.sh [--actors N] [--config FILE] [--run-dir DIR] [--iterations N] [--seed N]
#                       [--solver-iterations N] [--resume] [--bin DIR]
#                       [--listen ENDPOINT]... [--connect ENDPOINT]... [--run-id ID] [--first-actor N]
#                       [--host NAME] [--tunnel-arg ARG]...
#                       [--set KEY=VALUE]... [--record FILE] [--replay FILE [--steps-per-s R]]
#
# Builds the release binaries on first use (deploy/env.sh provides CPU
# libtorch), starts one learner and N actors (default 2) on a fresh run id
# (so a fresh iceoryx2 prefix), logs each process to DIR/logs/, and shows one
# progress line per iteration: a live line on a terminal, plain lines
# otherwise. At the end the learner prints a few lines: how the run stopped,
# the final evaluation on held-out episodes, and where the plots, final.gif,
# the TensorBoard files and DIR/summary.json are. The exit status is the
# learner's.
#
# Defaults: --config assets/config/fast.toml, --run-dir runs/<time>; --seed N
# replaces the config's ppo.seed and training.actor_seed; --solver-iterations
# N replaces physics.solver_iterations in the actors and in the run's record
# (give it again with --resume: the actors do not read the record); --bin DIR takes the
# learner and actor binaries from DIR instead of building release ones.
#
# While the learner runs, an actor that ends with any status but 0 or 2
# (killed, crashed, or 3: no learner) is started again with the same id
# (see "Restarts" below). Each restart is logged on stderr and in the
# actor's log. Ctrl-C, SIGTERM or a lost terminal stop every process cleanly
# and remove the run's shared memory; if this script is killed, the learner
# and actors get SIGTERM (--exit-with-parent) and stop cleanly by themselves.
#
# Across hosts (docs/operations.md, "Actors on other machines"): --listen ENDPOINT (a
# zenoh endpoint such as tcp/10.0.0.1:7447, repeatable) also starts this
# host's grasp-tunnel listening there; --connect ENDPOINT starts it
# connecting to another host's tunnel. A host given --connect and no
# --listen runs only its actors and the tunnel (no learner) and needs the
# learner host's --run-id ID; it ends when its actors end (the learner
# stops them). --first-actor N numbers this host's actors N, N+1, ...
# (unique in the run); --host NAME is the host name the actors' batches
# carry (default: the machine's); --tunnel-arg ARG passes ARG on to
# grasp-tunnel (TLS: --tunnel-arg --tls-root-ca --tunnel-arg FILE ...).
#
# --set KEY=VALUE (repeatable) replaces a config value in the learner, the
# actors, the tunnel and this script's own reads (`learner train --set`), recorded with
# the run. --record FILE has the first actor also append its fragments to
# FILE (`actor run --record`; a restarted actor does not record again).
# --replay FILE starts `actor replay --recording FILE` processes instead of
# physics actors (a load test of the learner, docs/scale.md), each at
# --steps-per-s R control steps per second (default 0: as fast as it can).
#
# Restarts follow the systemd units (deploy/systemd/, the one owner of the
# policy): an actor or the tunnel that ends with a status but 0 is started
# again after its unit's RestartSec, except for the units'
# RestartPreventExitStatus (2: bad input, which a restart cannot mend).
# More actors than the config's transport.max_actors allows are refused
# before anything starts (exit 2).
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=run_local.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

# The restart policy, read from the systemd units (their one owner).
actor_restart_s="$(grasp_unit_setting grasp-actor@.service RestartSec)"
tunnel_restart_s="$(grasp_unit_setting grasp-tunnel.service RestartSec)"
actor_no_restart_status="$(grasp_unit_setting grasp-actor@.service RestartPreventExitStatus)"
tunnel_no_restart_status="$(grasp_unit_setting grasp-tunnel.service RestartPreventExitStatus)"

actors=2
config="$repo/assets/config/fast.toml"
run_dir="" iterations="" seed="" bin="" solver_iterations=""
resume=0
listen=() connect=() tunnel_args=() given_run_id="" first_actor=0 host=""
sets=() record="" replay="" steps_per_s=""
grasp_own_flag() {
  [ $# -ge 2 ] || case "$1" in --listen | --connect | --run-id | --first-actor | --host | --tunnel-arg | --set | --record | --replay | --steps-per-s) grasp_bad_usage "$1 needs a value" ;; esac
  case "$1" in
    --set) sets+=(--set "$2"); grasp_used=2 ;;
    --record) record="$2"; grasp_used=2 ;;
    --replay) replay="$2"; grasp_used=2 ;;
    --steps-per-s) steps_per_s="$2"; grasp_used=2 ;;
    --resume) resume=1 ;;
    --listen) listen+=("$2"); grasp_used=2 ;;
    --connect) connect+=("$2"); grasp_used=2 ;;
    --tunnel-arg) tunnel_args+=("$2"); grasp_used=2 ;;
    --run-id) given_run_id="$2"; grasp_used=2 ;;
    --host) host="$2"; grasp_used=2 ;;
    --first-actor)
      grasp_non_negative_int "$1" "$2"
      first_actor="$2"
      grasp_used=2
      ;;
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
grasp_config_sets=("${sets[@]}")
[ -z "$steps_per_s" ] || [ -n "$replay" ] || grasp_bad_usage "--steps-per-s paces replay actors: give --replay FILE too"
if [ -n "$replay" ]; then
  [ -z "$record" ] || grasp_bad_usage "--record records physics actors; --replay runs none"
  [ -f "$replay" ] || { echo "$grasp_script: --replay $replay: no such recording" >&2; exit 2; }
  replay="$(cd "$(dirname "$replay")" && pwd)/$(basename "$replay")"
  grasp_actor_command=(replay --recording "$replay" --steps-per-s "${steps_per_s:-0}")
fi
if [ -n "$record" ]; then
  record="$(cd "$(dirname "$record")" && pwd)/$(basename "$record")"
fi
# Only actors and the tunnel here: the learner is on the host connected to.
actors_only=0
[ ${#connect[@]} -gt 0 ] && [ ${#listen[@]} -eq 0 ] && actors_only=1
if [ "$actors_only" = 1 ] && [ -z "$given_run_id" ]; then
  grasp_bad_usage "--connect without --listen runs actors for another host's learner: give its --run-id"
fi
tunnel=0
[ $((${#listen[@]} + ${#connect[@]})) -gt 0 ] && tunnel=1
[ "$tunnel" = 1 ] && grasp_with_tunnel=1
grasp_setup_run local
if [ -n "$given_run_id" ]; then
  run_id="$given_run_id"
fi

learner_args=(--progress text "${sets[@]}")
[ -n "$iterations" ] && learner_args+=(--iterations "$iterations")
[ -n "$seed" ] && learner_args+=(--seed "$seed")
[ "$resume" = 1 ] && learner_args+=(--resume)
actor_args=("${sets[@]}")
[ -n "$host" ] && actor_args+=(--host "$host")
if [ -z "$replay" ]; then
  # Replay actors have no physics and no sampling seed.
  [ -n "$seed" ] && actor_args+=(--seed "$seed")
  [ -n "$solver_iterations" ] && actor_args+=(--solver-iterations "$solver_iterations")
fi
[ -n "$solver_iterations" ] && learner_args+=(--solver-iterations "$solver_iterations")

# Refused before anything starts: ids the run's transport.max_actors does
# not allow (their actors would exit 2 at once).
max_actors="$(grasp_config_get transport.max_actors)"
if [ $((first_actor + actors)) -gt "$max_actors" ]; then
  echo "$grasp_script: --actors $actors (ids from $first_actor) needs actor ids up to $((first_actor + actors - 1)), but transport.max_actors = $max_actors in $config allows 0..$max_actors; give fewer actors or raise transport.max_actors" >&2
  exit 2
fi
actor_ids=()
for ((i = 0; i < actors; i++)); do actor_ids+=($((first_actor + i))); done
tunnel_flags=("${tunnel_args[@]}" "${sets[@]}")
for e in "${listen[@]}"; do tunnel_flags+=(--listen "$e"); done
for e in "${connect[@]}"; do tunnel_flags+=(--connect "$e"); done

echo "$grasp_script: run $run_id, $actors actors (ids ${actor_ids[*]}), config $config, logs in $logs/" >&2
# This invocation's logs: the restarts of its actors append to them.
: >"$logs/progress.txt"
if [ "$tunnel" = 1 ]; then
  : >"$logs/tunnel.log"
  : >"$logs/tunnel.report"
  grasp_start_tunnel "${tunnel_flags[@]}"
fi
if [ "$actors_only" = 0 ]; then
  : >"$logs/learner.log"
  grasp_start_learner "${learner_args[@]}"
fi
for i in "${actor_ids[@]}"; do
  : >"$logs/actor-$i.json"
  : >"$logs/actor-$i.log"
  if [ -n "$record" ] && [ "$i" = "${actor_ids[0]}" ]; then
    grasp_start_actor "$i" "" "${actor_args[@]}" --record "$record"
  else
    grasp_start_actor "$i" "" "${actor_args[@]}"
  fi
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

# Per actor: the restart's due time (ms; empty when it runs or ended), and
# whether it ended for good (status 0, or a status its unit never restarts).
declare -a restart_due_ms=() ended=()
supervise_actors() {
  local i status ran_s
  grasp_clock_ms
  for i in "${actor_ids[@]}"; do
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
    if grasp_status_in "$status" "$actor_no_restart_status"; then
      ended[i]=1
      log_restart "$i" "actor $i (pid ${grasp_actor_pid[i]}) exited with status $status (bad input) after $ran_s s; not restarting it (RestartPreventExitStatus=$actor_no_restart_status, grasp-actor@.service); see $logs/actor-$i.log"
      continue
    fi
    restart_due_ms[i]=$((grasp_now_ms + actor_restart_s * 1000))
    log_restart "$i" "actor $i (pid ${grasp_actor_pid[i]}) exited with status $status after $ran_s s; restarting it in $actor_restart_s s (RestartSec, grasp-actor@.service)"
  done
}

# The tunnel: started again after its unit's RestartSec when it ends with a
# status but 0 and but its unit's RestartPreventExitStatus.
tunnel_due_ms=""
supervise_tunnel() {
  [ "$tunnel" = 1 ] || return 0
  grasp_clock_ms
  if [ -n "$tunnel_due_ms" ]; then
    if [ "$grasp_now_ms" -ge "$tunnel_due_ms" ]; then
      tunnel_due_ms=""
      grasp_start_tunnel "${tunnel_flags[@]}"
      echo "$grasp_script: tunnel restarted (pid $grasp_tunnel_pid)" >&2
    fi
    return 0
  fi
  grasp_alive "$grasp_tunnel_pid" && return 0
  local status=0
  wait "$grasp_tunnel_pid" 2>/dev/null || status=$?
  if [ "$status" = 0 ]; then tunnel=0; return 0; fi
  if grasp_status_in "$status" "$tunnel_no_restart_status"; then
    echo "$grasp_script: the tunnel (pid $grasp_tunnel_pid) exited with status $status (bad input); not restarting it (RestartPreventExitStatus, grasp-tunnel.service); see $logs/tunnel.log" >&2
    tunnel=0
    return 0
  fi
  echo "$grasp_script: the tunnel (pid $grasp_tunnel_pid) exited with status $status; restarting it in $tunnel_restart_s s (RestartSec, grasp-tunnel.service; see $logs/tunnel.log)" >&2
  tunnel_due_ms=$((grasp_now_ms + tunnel_restart_s * 1000))
}

# actors_running: true while an actor of this host runs or is due to restart.
actors_running() {
  local i
  for i in "${actor_ids[@]}"; do
    [ -n "${ended[i]:-}" ] && continue
    [ -n "${restart_due_ms[i]:-}" ] && return 0
    grasp_alive "${grasp_actor_pid[i]}" && return 0
  done
  return 1
}

if [ "$actors_only" = 1 ]; then
  # No learner here: this host's part ends when its actors have (the
  # learner's stop ends them with status 0).
  while actors_running; do
    supervise_actors
    supervise_tunnel
    sleep 0.2
  done
  grasp_cleanup
  echo "$grasp_script: every actor of this host ended" >&2
  exit 0
fi

while grasp_alive "$grasp_learner_pid"; do
  show_progress
  supervise_actors
  supervise_tunnel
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
if [ "$status" != 0 ]; then echo "$grasp_script: the learner exited with status $status; see $logs/learner.log" >&2; fi
exit "$status"
