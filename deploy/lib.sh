# Sourced by the scripts in deploy/ that start runs (run_local.sh, chaos.sh,
# soak.sh): their common flags, the binaries, config values and results read
# through the binaries (`learner config get`, `learner verify-run`), starting
# and stopping the run's processes, and removing the run's files.
#
# The caller sets `repo` (the repository) and `grasp_script` (its name, for
# messages) before sourcing, and `set -euo pipefail`. Functions exit 2 on bad
# input. Variables they set:
#   actors config run_dir iterations seed bin   the common flags (grasp_parse_flags)
#   logs run_id                                 grasp_setup_run
#   grasp_learner_pid grasp_actor_pid[ID]       grasp_start_learner, grasp_start_actor
#   grasp_tunnel_pid                            grasp_start_tunnel
# A caller that starts a tunnel sets grasp_with_tunnel=1 before
# grasp_setup_run, so the tunnel binary is built (and checked) too.
#   grasp_result[KEY]                           grasp_report, grasp_verify_run

declare -a grasp_actor_pid=() grasp_actor_started_ms=()
declare -A grasp_result=()
grasp_learner_pid=""
grasp_tunnel_pid=""
grasp_with_tunnel="${grasp_with_tunnel:-0}"
run_id=""

# grasp_usage [STATUS]: prints the calling script's header comment (its
# usage) on stderr and exits with STATUS (default 2).
grasp_usage() {
  local line
  while IFS= read -r line; do
    case "$line" in
      '#!'*) ;;
      '#'*) line="${line#\#}"; printf '%s\n' "${line# }" ;;
      *) break ;;
    esac
  done <"$0" >&2
  exit "${1:-2}"
}

# grasp_bad_usage MESSAGE: MESSAGE and the usage on stderr; exit 2.
grasp_bad_usage() {
  echo "$grasp_script: $1" >&2
  grasp_usage 2
}

# grasp_parse_flags "FLAG..." ARG...: parses the command line ARG... The
# common flags named in the first argument (of --actors, --config,
# --run-dir, --iterations, --seed, --bin) each set the variable of their
# name (actors, config, run_dir, iterations, seed, bin); -h/--help prints
# the usage. Any other word goes to the caller's function grasp_own_flag
# (called with the remaining words), which takes it by returning 0 with
# grasp_used set to the words it used, or returns 1: an unknown argument.
grasp_parse_flags() {
  local accepted=" $1 " name
  shift
  while [ $# -gt 0 ]; do
    grasp_used=1
    case "$1" in -h | --help) grasp_usage 0 ;; esac
    if [[ "$1" == --* && "$accepted" == *" $1 "* ]]; then
      [ $# -ge 2 ] || grasp_bad_usage "$1 needs a value"
      name="${1#--}"
      printf -v "${name//-/_}" '%s' "$2"
      grasp_used=2
    elif ! { declare -F grasp_own_flag >/dev/null && grasp_own_flag "$@"; }; then
      grasp_bad_usage "unknown argument '$1'"
    fi
    shift "$grasp_used"
  done
}

# grasp_positive_int FLAG VALUE: exits 2 unless VALUE is a positive integer.
grasp_positive_int() {
  case "$2" in '' | *[!0-9]* | 0) echo "$grasp_script: $1 must be a positive integer, got '$2'" >&2; exit 2 ;; esac
}

# grasp_non_negative_int FLAG VALUE: exits 2 unless VALUE is an integer >= 0.
grasp_non_negative_int() {
  case "$2" in '' | *[!0-9]*) echo "$grasp_script: $1 must be a non-negative integer, got '$2'" >&2; exit 2 ;; esac
}

# grasp_check_flags: checks the common flags that are set (actors, and
# iterations, seed if given) and makes config an absolute path; exits 2 if
# one is wrong or the config file is missing.
grasp_check_flags() {
  grasp_positive_int --actors "$actors"
  [ -z "${iterations:-}" ] || grasp_positive_int --iterations "$iterations"
  [ -z "${seed:-}" ] || grasp_non_negative_int --seed "$seed"
  [ -f "$config" ] || { echo "$grasp_script: $config: no such config file" >&2; exit 2; }
  config="$(cd "$(dirname "$config")" && pwd)/$(basename "$config")"
}

# grasp_bin_dir REPO [DIR]: prints the folder of the learner and actor
# binaries (and grasp-tunnel when grasp_with_tunnel=1): DIR if given, else
# the release build (built first unless GRASP_SKIP_BUILD is set;
# deploy/env.sh provides libtorch; the tunnel, which links zenoh, only when
# needed). Exits 2 if they are missing.
grasp_bin_dir() {
  local repo="$1" bin="${2:-}"
  if [ -z "$bin" ]; then
    # shellcheck source=deploy/env.sh
    source "$repo/deploy/env.sh"
    bin="${CARGO_TARGET_DIR:-$repo/target}/release"
    if [ -z "${GRASP_SKIP_BUILD:-}" ]; then
      echo "$grasp_script: building the release binaries (first use takes minutes)" >&2
      local wanted=(--bin learner --bin actor)
      [ "$grasp_with_tunnel" = 1 ] && wanted+=(--bin grasp-tunnel)
      (cd "$repo" && cargo build --release --locked "${wanted[@]}" >&2)
    fi
  fi
  [ -x "$bin/learner" ] && [ -x "$bin/actor" ] || { echo "$grasp_script: no learner/actor binaries in $bin" >&2; exit 2; }
  if [ "$grasp_with_tunnel" = 1 ] && [ ! -x "$bin/grasp-tunnel" ]; then
    echo "$grasp_script: no grasp-tunnel binary in $bin" >&2
    exit 2
  fi
  (cd "$bin" && pwd)
}

# grasp_unit_setting UNIT KEY: prints KEY's value in deploy/systemd/UNIT
# (its last `KEY=` line, as systemd reads it); exits 2 if it has none.
grasp_unit_setting() {
  local file="$repo/deploy/systemd/$1" value
  value="$(sed -n "s/^$2=//p" "$file" | tail -n 1)"
  [ -n "$value" ] || { echo "$grasp_script: $file has no $2= setting" >&2; exit 2; }
  printf '%s\n' "$value"
}

# grasp_status_in STATUS "STATUS...": true if STATUS is one of the
# space-separated list (a unit's RestartPreventExitStatus).
grasp_status_in() {
  case " $2 " in *" $1 "*) return 0 ;; *) return 1 ;; esac
}

# grasp_config_get KEY: prints the config's value at the dotted KEY
# (`learner config get`: strings bare); exits 2 with its message if the
# config is invalid or has no such key.
grasp_config_get() {
  "$bin/learner" config get "$1" --config "$config" "${grasp_config_sets[@]}" || exit 2
}
# The --set KEY=VALUE flags (`--set` `KEY=VALUE` pairs) a script gives the
# binaries: grasp_config_get reads the config with them.
grasp_config_sets=()
# What grasp_start_actor runs: `actor run`, or `actor replay --recording FILE ...`.
grasp_actor_command=(run)

# grasp_setup_run NAME [DIR_PREFIX]: the run's folder (run_dir, default
# runs/DIR_PREFIX<UTC time>; logs in its logs/), the binaries (bin), a
# fresh run id (NAME-<time>-<pid>; the learner and the actors share it, it
# is the iceoryx2 prefix's tail), after checking the config is one the binaries take. Then
# installs the traps: on exit every process of the run is stopped and the
# run's files removed; SIGINT, SIGTERM and SIGHUP (a lost terminal) do the
# same and exit 130.
grasp_setup_run() {
  if [ -z "${run_dir:-}" ]; then run_dir="$repo/runs/${2:-}$(date -u +%Y%m%d-%H%M%S)"; fi
  mkdir -p "$run_dir/logs"
  run_dir="$(cd "$run_dir" && pwd)"
  logs="$run_dir/logs"
  bin="$(grasp_bin_dir "$repo" "${bin:-}")"
  # A config the binaries refuse stops here, before anything starts (exit 2).
  grasp_config_get transport.iceoryx2_prefix >/dev/null
  run_id="$1-$(date -u +%H%M%S)-$$"
  trap grasp_on_signal INT TERM HUP
  trap grasp_cleanup EXIT
}

# grasp_cpu_ticks PID: user + system CPU time of PID in clock ticks
# (fields 14 and 15 of /proc/PID/stat; `getconf CLK_TCK` per second); 0 if
# PID is gone.
grasp_cpu_ticks() {
  local stat fields
  stat="$(cat "/proc/$1/stat" 2>/dev/null)" || { echo 0; return; }
  read -ra fields <<<"${stat##*) }"  # the fields after the command name, from field 3 on
  echo $((fields[11] + fields[12]))
}

# grasp_clock_ms: sets grasp_now_ms to the wall-clock time in milliseconds.
grasp_clock_ms() {
  local us="${EPOCHREALTIME/[.,]/}"
  grasp_now_ms=$((us / 1000))
}

# grasp_spawn OUT ERR PROGRAM ARG...: PROGRAM --exit-with-parent ARG... in
# the background, standard output appended to OUT, standard error to ERR.
# The process gets SIGTERM when this script ends, however it ends, and
# ignores SIGHUP: on a lost terminal this script stops it cleanly.
grasp_spawn() {
  local out="$1" err="$2" program="$3"
  shift 3
  (
    trap '' HUP
    exec "$program" --exit-with-parent "$@"
  ) >>"$out" 2>>"$err" &
}

# grasp_start_learner ARG...: `learner train` of the run with ARG... added;
# output appended to logs/progress.txt, log to logs/learner.log. Sets
# grasp_learner_pid.
grasp_start_learner() {
  grasp_spawn "$logs/progress.txt" "$logs/learner.log" "$bin/learner" --log-format json train \
    --config "$config" --run-dir "$run_dir" --run-id "$run_id" "$@"
  grasp_learner_pid=$!
}

# grasp_start_actor ID [NAME [ARG...]]: `actor run` (or grasp_actor_command) as actor ID of the run
# with ARG... added; its report appended to logs/NAME.json, its log to
# logs/NAME.log (NAME: actor-ID when empty). Sets grasp_actor_pid[ID] and
# grasp_actor_started_ms[ID].
grasp_start_actor() {
  local id="$1" name="${2:-actor-$1}"
  shift "$(($# < 2 ? $# : 2))"
  grasp_spawn "$logs/$name.json" "$logs/$name.log" "$bin/actor" --log-format json "${grasp_actor_command[@]}" \
    --config "$config" --run-id "$run_id" --actor-id "$id" "$@"
  grasp_actor_pid[id]=$!
  grasp_clock_ms
  grasp_actor_started_ms[id]=$grasp_now_ms
}

# grasp_start_tunnel ARG...: this host's `grasp-tunnel` of the run with
# ARG... added (--listen/--connect ...); its report (`key value` lines
# when it ends: what its link got to, --report-lines) appended to
# logs/tunnel.report, its log to logs/tunnel.log. Sets grasp_tunnel_pid.
grasp_start_tunnel() {
  grasp_spawn "$logs/tunnel.report" "$logs/tunnel.log" "$bin/grasp-tunnel" --log-format json --report-lines \
    --config "$config" --run-id "$run_id" "$@"
  grasp_tunnel_pid=$!
}

# grasp_alive PID...: true while one of them runs (ended children are
# reaped by bash at once, so an ended one no longer counts).
grasp_alive() {
  local pid
  for pid in "$@"; do kill -0 "$pid" 2>/dev/null && return 0; done
  return 1
}

# grasp_wait_for SECONDS PID...: waits until none of PID... runs, at most
# SECONDS (whole seconds); false if one still runs.
grasp_wait_for() {
  local tenths=$(($1 * 10)) t
  shift
  for ((t = 0; t < tenths; t++)); do
    grasp_alive "$@" || return 0
    sleep 0.1
  done
  ! grasp_alive "$@"
}

# grasp_stop_all: every process this script started that still runs gets
# SIGTERM (the learner then writes its final checkpoint and stops the
# actors), 10 s to end, then SIGKILL; all are reaped. The tunnel goes last,
# half a second after the others ended: the learner's stop must still
# reach the actors of other hosts.
grasp_stop_all() {
  local pids pid others=()
  mapfile -t pids < <(jobs -pr)
  [ ${#pids[@]} -gt 0 ] || return 0
  for pid in "${pids[@]}"; do [ "$pid" = "$grasp_tunnel_pid" ] || others+=("$pid"); done
  if [ ${#others[@]} -gt 0 ]; then
    grasp_stop_pids "${others[@]}"
    [ ${#others[@]} = ${#pids[@]} ] || sleep 0.5
  fi
  [ ${#others[@]} = ${#pids[@]} ] || grasp_stop_pids "$grasp_tunnel_pid"
}

# grasp_stop_pids PID...: SIGTERM, 10 s to end, then SIGKILL; reaped.
grasp_stop_pids() {
  local pid
  for pid in "$@"; do kill -TERM "$pid" 2>/dev/null || true; done
  grasp_wait_for 10 "$@" || true
  for pid in "$@"; do
    kill -KILL "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  done
}

# grasp_run_files [--remove]: `learner run-files` of the run (the protocol
# owns the naming rule): its `shared_memory N`, `iceoryx2 N` (and with
# --remove, `left N`) lines.
grasp_run_files() {
  "$bin/learner" run-files --config "$config" --run-id "$run_id" "$@"
}

# grasp_remove_run_files: removes whatever of the run is left in /dev/shm
# and /tmp/iceoryx2 (call it once every process of the run ended).
grasp_remove_run_files() {
  [ -n "$run_id" ] && [ -n "${bin:-}" ] && [ -x "$bin/learner" ] || return 0
  grasp_run_files --remove >/dev/null 2>&1 || true
}

# grasp_shm_count: the run's files in /dev/shm.
grasp_shm_count() {
  grasp_run_files | grasp_value_of shared_memory
}

# grasp_iox_count: the run's files and folders under /tmp/iceoryx2.
grasp_iox_count() {
  grasp_run_files | grasp_value_of iceoryx2
}

# grasp_cleanup: the EXIT trap: stops every process (grasp_stop_all) and
# removes the run's files.
grasp_cleanup() {
  trap - INT TERM HUP EXIT
  grasp_stop_all
  grasp_remove_run_files
}

# grasp_on_signal: the SIGINT/SIGTERM/SIGHUP trap: grasp_cleanup, exit 130.
grasp_on_signal() {
  trap - INT TERM HUP
  { echo && echo "$grasp_script: interrupted; stopping every process"; } >&2 2>/dev/null || true
  grasp_cleanup
  exit 130
}

# grasp_report KEY VALUE: prints the result line `KEY VALUE` and stores it in grasp_result[KEY].
grasp_report() {
  grasp_result[$1]="$2"
  printf '%s %s\n' "$1" "$2"
}

# grasp_value_of KEY: prints the value of the `KEY value` line on standard
# input (a binary's report); exit status 1 if there is none.
grasp_value_of() {
  local key value found=1
  while read -r key value; do
    if [ "$key" = "$1" ]; then
      printf '%s\n' "$value"
      found=0
    fi
  done
  return "$found"
}

# grasp_report_lines: grasp_report for each `key value` line on standard input.
grasp_report_lines() {
  local key value
  while read -r key value; do grasp_report "$key" "$value"; done
}

# grasp_verify_run [ARG...]: `learner verify-run` on the run with ARG...
# added (--local-host NAME: the batches split by host too; the overrides it
# was trained with come from its run.json); reports its `key value` lines
# (grasp_report; string values without their JSON quotes). On an
# inconsistent run, returns its status with its message on stdout.
grasp_verify_run() {
  local out status=0
  out="$("$bin/learner" verify-run --config "$config" --run-dir "$run_dir" "$@" 2>"$logs/verify-run.err")" || status=$?
  if [ "$status" != 0 ]; then
    cat "$logs/verify-run.err"
    return "$status"
  fi
  local key value
  while read -r key value; do
    value="${value#\"}"
    grasp_report "$key" "${value%\"}"
  done <<<"$out"
}
