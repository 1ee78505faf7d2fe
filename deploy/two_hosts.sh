#!/usr/bin/env bash
# One training across two hosts, on one machine: two network namespaces
# joined by a veth pair (addresses only inside them), each host's processes
# in their own mount namespace with private tmpfs on /dev/shm and
# /tmp/iceoryx2 and their own host name, so nothing crosses but the network.
#
#   deploy/two_hosts.sh [--config FILE] [--iterations N] [--seed N] [--run-dir DIR] [--bin DIR]
#                       [--timeout S] [--tunnel-arg ARG]... [--host-b-tunnel-arg ARG]... [--host-b-wait S]
#                       [--fault kill-tunnel|link-down] [--host-b-config FILE] [--host-b-run-id ID]
#                       [--host-b-actors N] [--replay FILE] [--set KEY=VALUE]...
#
# Host A (host-a) runs the learner, actor 0 and grasp-tunnel listening on its
# veth address; host B (host-b) runs actor 1 (actors 1..N with
# --host-b-actors N) and grasp-tunnel connecting to A; each host through
# deploy/run_local.sh (--listen / --connect). --replay FILE makes every
# actor an `actor replay` of FILE (docs/scale.md); --set KEY=VALUE goes to
# both hosts' processes (run_local.sh --set). Defaults:
# assets/config/fast.toml, 6 iterations, release binaries (built first),
# a 600 s watchdog. --tunnel-arg ARG goes to both tunnels (TLS: the
# --tls-* flags of grasp-tunnel; the endpoint is then tls/), unless
# --host-b-tunnel-arg ARG gives host B's its own (a certificate of another
# CA, say); host B gets --host-b-wait S (60) to end after host A. --host-b-config
# FILE and --host-b-run-id ID give host B another config (another protocol
# fingerprint, say) or run id: its tunnel must then meet host A's in nothing.
# --fault, once 2 of host B's batches were used: kill-tunnel = kill -9 of
# host B's tunnel (run_local.sh starts it again after 1 s; the script waits
# until the new one says it runs), link-down = host B's veth down until the
# learner trained 2 iterations on host A's batches alone (it gave up waiting
# for host B's, tunnel.remote_actor_timeout_s). Then it waits until 2 more
# of host B's batches were used after the fault (the remote actor
# rejoined), and stops the learner with SIGTERM (exit 130); it checks that
# host A's actor trained on meanwhile. Needs root, `ip netns` and
# `unshare`; without them it exits 2 naming what is missing.
#
# The tunnels listen on the port of the config's tunnel.listen (its first
# endpoint), on host A's veth address. Host B starts once host A's tunnel
# says it runs (grasp-tunnel --ready-file).
#
# Prints `key value` lines (the learner's exit status, both hosts', the
# tunnels' reports as host_a_tunnel_* and host_b_tunnel_*: link = connected,
# host_a_tunnel_cpu_percent and host_b_tunnel_cpu_percent: each tunnel's CPU
# time in percent of one core while the learner's host ran,
# no_shared_namespace or no_peer, refusal_cause, wake-ups; verify-run's
# lines with --local-host host-a: batches per host, the remote batches'
# latency from the actor's send to the learner's receive, policy lag) and
# `two_hosts ok` last when every check held; else `two_hosts failed: ...`
# and exit 1. Namespaces and processes are removed on every exit.
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=two_hosts.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

actors=1
config="$repo/assets/config/fast.toml"
run_dir="" iterations=6 seed="" bin=""
timeout_s=600
host_b_wait_s=60
fault="" config_b="" run_id_b="" host_b_actors=1 replay=""
tunnel_args=() tunnel_args_b=() sets=()
grasp_own_flag() {
  [ $# -ge 2 ] || case "$1" in --timeout | --tunnel-arg | --host-b-* | --fault) grasp_bad_usage "$1 needs a value" ;; esac
  case "$1" in
    --timeout) grasp_positive_int "$1" "$2"; timeout_s="$2"; grasp_used=2 ;;
    --host-b-wait) grasp_positive_int "$1" "$2"; host_b_wait_s="$2"; grasp_used=2 ;;
    --host-b-config) config_b="$2"; grasp_used=2 ;;
    --host-b-run-id) run_id_b="$2"; grasp_used=2 ;;
    --host-b-actors) grasp_positive_int "$1" "$2"; host_b_actors="$2"; grasp_used=2 ;;
    --replay) replay="$2"; grasp_used=2 ;;
    --set) sets+=(--set "$2"); grasp_used=2 ;;
    --fault)
      case "$2" in kill-tunnel | link-down) fault="$2" ;; *) grasp_bad_usage "--fault: kill-tunnel or link-down, not '$2'" ;; esac
      grasp_used=2
      ;;
    --tunnel-arg) tunnel_args+=("$2"); grasp_used=2 ;;
    --host-b-tunnel-arg) tunnel_args_b+=("$2"); grasp_used=2 ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--config --run-dir --iterations --seed --bin" "$@"
grasp_check_flags
grasp_config_sets=("${sets[@]}")

# What this needs, named when missing: never a silent pass.
missing=()
[ "$(id -u)" = 0 ] || missing+=("root (network and mount namespaces)")
for tool in ip unshare mount hostname; do
  command -v "$tool" >/dev/null || missing+=("$tool")
done
if [ ${#missing[@]} -eq 0 ] && ! ip netns list >/dev/null 2>&1; then missing+=("ip netns"); fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "$grasp_script: cannot run: needs $(IFS=,; echo "${missing[*]}")" >&2
  exit 2
fi

grasp_with_tunnel=1
grasp_setup_run two-hosts
ns_a="grasp-a-$$" ns_b="grasp-b-$$"
veth_a="gva$$" veth_b="gvb$$"
addr_a=10.77.0.1 addr_b=10.77.0.2
# The port is the config's (tunnel.listen), on host A's veth address.
listen_default="$(grasp_config_get tunnel.listen.0)"
port="${listen_default##*:}"

# Every exit: the hosts' launchers stopped (they stop their processes and
# remove their files), whatever still runs in the namespaces killed, the
# namespaces (and with them the veth pair) removed.
two_hosts_cleanup() {
  trap - INT TERM HUP EXIT
  grasp_stop_all
  local ns pid
  for ns in "$ns_a" "$ns_b"; do
    ip netns list 2>/dev/null | grep -q "^$ns\b" || continue
    for pid in $(ip netns pids "$ns" 2>/dev/null); do kill -KILL "$pid" 2>/dev/null || true; done
    ip netns del "$ns" 2>/dev/null || true
  done
  grasp_remove_run_files
}
trap two_hosts_cleanup EXIT
trap 'two_hosts_cleanup; exit 130' INT TERM HUP

ip netns add "$ns_a"
ip netns add "$ns_b"
ip link add "$veth_a" type veth peer name "$veth_b"
ip link set "$veth_a" netns "$ns_a"
ip link set "$veth_b" netns "$ns_b"
ip -n "$ns_a" addr add "$addr_a/24" dev "$veth_a"
ip -n "$ns_b" addr add "$addr_b/24" dev "$veth_b"
for ns in "$ns_a" "$ns_b"; do ip -n "$ns" link set lo up; done
ip -n "$ns_a" link set "$veth_a" up
ip -n "$ns_b" link set "$veth_b" up

# on_host NS NAME LOG COMMAND...: COMMAND in network namespace NS, in a new
# mount and UTS namespace with private /dev/shm and /tmp/iceoryx2 and host
# name NAME; output to LOG. In the background.
on_host() {
  local ns="$1" name="$2" log="$3"
  shift 3
  ip netns exec "$ns" unshare --mount --uts --propagation private bash -c '
    set -e
    mount -t tmpfs -o mode=1777 grasp-shm /dev/shm
    mkdir -p /tmp/iceoryx2
    mount -t tmpfs -o mode=1777 grasp-iceoryx2 /tmp/iceoryx2
    hostname "$1"
    shift
    exec "$@"' _ "$name" "$@" >"$log" 2>&1 &
}

host_b_dir="$run_dir/host-b"
mkdir -p "$host_b_dir"
common=(--bin "$bin" "${sets[@]}")
[ -n "$replay" ] && common+=(--replay "$replay")
common_a=("${common[@]}" --actors 1 --config "$config" --run-id "$run_id")
common_b=("${common[@]}" --actors "$host_b_actors" --config "${config_b:-$config}" --run-id "${run_id_b:-$run_id}")
[ ${#tunnel_args_b[@]} -gt 0 ] || tunnel_args_b=("${tunnel_args[@]}")
failures_early=()  # found before the run ended
ready_a="$logs/tunnel.ready" ready_b="$host_b_dir/logs/tunnel.ready"
flags_a=(--tunnel-arg --ready-file --tunnel-arg "$ready_a")
flags_b=(--tunnel-arg --ready-file --tunnel-arg "$ready_b")
for arg in "${tunnel_args[@]}"; do flags_a+=(--tunnel-arg "$arg"); done
for arg in "${tunnel_args_b[@]}"; do flags_b+=(--tunnel-arg "$arg"); done
learner_flags=(--iterations "$iterations")
[ -n "$seed" ] && learner_flags+=(--seed "$seed")
endpoint="tcp/$addr_a:$port"
case " ${tunnel_args[*]} " in *" --tls-root-ca "*) endpoint="tls/$addr_a:$port" ;; esac

echo "$grasp_script: run $run_id: host-a ($ns_a, $addr_a: learner, actor 0, tunnel on $endpoint), host-b ($ns_b, $addr_b: actors 1..$host_b_actors, tunnel)" >&2
on_host "$ns_a" host-a "$logs/host-a.out" bash "$repo/deploy/run_local.sh" "${common_a[@]}" "${flags_a[@]}" "${learner_flags[@]}" \
  --run-dir "$run_dir" --first-actor 0 --listen "$endpoint"
pid_a=$!

# wait_ready FILE SECONDS PID: true once the tunnel wrote its --ready-file
# FILE, false after SECONDS or when PID (its host's launcher) ended.
wait_ready() {
  local t
  for ((t = 0; t < $2 * 10; t++)); do
    [ -s "$1" ] && return 0
    grasp_alive "$3" || return 1
    sleep 0.1
  done
  return 1
}

# Host B once host A's tunnel listens (B's would retry, but 1-4 s apart).
wait_ready "$ready_a" 60 "$pid_a" || failures_early+=("host-a's tunnel did not start within 60 s; see $logs/tunnel.log")
on_host "$ns_b" host-b "$logs/host-b.out" bash "$repo/deploy/run_local.sh" "${common_b[@]}" "${flags_b[@]}" \
  --run-dir "$host_b_dir" --first-actor 1 --connect "$endpoint"
pid_b=$!

# batches_since ITERATION [UNTIL]: while the run goes on, `host count` lines
# of the batches the learner used after ITERATION (up to UNTIL), `alone
# N`, the iterations after ITERATION trained on host-a's batches only, and
# `last N`, the last iteration the learner recorded (its batches.jsonl).
batches_since() {
  "$bin/learner" batches-by-host --run-dir "$run_dir" --local-host host-a --since "$1" ${2:+--until "$2"}
}

# wait_for_batches SINCE HOST N: waits (watchdog --timeout) until N of HOST's
# batches after iteration SINCE were used; sets seen_last (the last iteration).
wait_for_batches() {
  local key value n=0 t
  for ((t = 0; t < timeout_s * 5; t++)); do
    while read -r key value; do
      if [ "$key" = last ]; then seen_last="$value"; fi
      if [ "$key" = "$2" ]; then n="$value"; fi
    done < <(batches_since "$1")
    [ "$n" -ge "$3" ] && return 0
    grasp_alive "$pid_a" || return 1
    sleep 0.2
  done
  return 1
}

seen_last=0
if [ -n "$fault" ]; then
  fault_ok=1
  wait_for_batches 0 host-b 2 || fault_ok=0
  fault_from="$seen_last"
  if [ "$fault" = kill-tunnel ]; then
    rm -f "$ready_b"  # the tunnel started again writes it anew
    for pid in $(ip netns pids "$ns_b"); do
      if [ "$(cat "/proc/$pid/comm" 2>/dev/null)" = grasp-tunnel ]; then
        kill -KILL "$pid" && grasp_report fault_killed_tunnel_pid "$pid"
      fi
    done
    # Host B's run_local.sh starts it again after 1 s.
    wait_ready "$ready_b" 60 "$pid_b" || failures_early+=("host-b's tunnel was not started again within 60 s")
  else
    ip -n "$ns_b" link set "$veth_b" down
    # Down until the learner gave up waiting for host B's share and
    # trained 2 iterations on host A's batches alone.
    wait_for_batches "$fault_from" alone 2 || failures_early+=("the learner did not train on without host-b")
    ip -n "$ns_b" link set "$veth_b" up
  fi
  wait_for_batches "$fault_from" host-a 0 || true  # sets seen_last: now
  fault_to="$seen_last"
  grasp_report fault "$fault"
  grasp_report fault_iterations "$fault_from-$fault_to"
  # Host A's actor went on during the fault; host B's rejoined after it.
  while read -r key value; do
    if [ "$key" = host-a ]; then grasp_report local_batches_during_fault "$value"; fi
  done < <(batches_since "$fault_from" "$fault_to")
  if wait_for_batches "$fault_to" host-b 2; then
    while read -r key value; do
      if [ "$key" = host-b ]; then grasp_report remote_batches_after_fault "$value"; fi
    done < <(batches_since "$fault_to")
  else
    grasp_report remote_batches_after_fault 0
  fi
  [ "$fault_ok" = 1 ] || failures_early+=("no batch of host-b's before the fault")
  kill -TERM "$pid_a" 2>/dev/null || true
fi

# The tunnels' CPU: each one's clock ticks (user + system) and the seconds
# it was seen running, sampled while the learner's host runs (their pids
# are in their ready files). A restarted tunnel counts from its start.
declare -A tunnel_pid=() tunnel_ticks=() tunnel_first_s=() tunnel_last_s=()
sample_tunnels() {
  local host file pid
  for host in a b; do
    file="$ready_a"
    [ "$host" = b ] && file="$ready_b"
    pid="$(sed -n 's/.*"pid": *\([0-9]*\).*/\1/p' "$file" 2>/dev/null || true)"
    [ -n "$pid" ] && [ -d "/proc/$pid" ] || continue
    if [ "${tunnel_pid[$host]:-}" != "$pid" ]; then
      tunnel_pid[$host]="$pid"
      tunnel_first_s[$host]="$SECONDS"
    fi
    tunnel_ticks[$host]="$(grasp_cpu_ticks "$pid")"
    tunnel_last_s[$host]="$SECONDS"
  done
}

# The watchdog: the learner's host must finish within --timeout.
status_a=""
for ((t = 0; t < timeout_s * 5; t++)); do
  grasp_alive "$pid_a" || break
  sample_tunnels
  sleep 0.2
done
hz="$(getconf CLK_TCK)"
for host in a b; do
  if [ -n "${tunnel_pid[$host]:-}" ]; then
    grasp_report "host_${host}_tunnel_cpu_percent" "$(awk -v t="${tunnel_ticks[$host]}" -v hz="$hz" \
      -v s="$((tunnel_last_s[$host] - tunnel_first_s[$host]))" 'BEGIN { printf "%.1f", (s > 0 ? 100 * t / hz / s : 0) }')"
  fi
done
if grasp_alive "$pid_a"; then
  echo "$grasp_script: watchdog: host-a still running after $timeout_s s" >&2
  status_a=timeout
else
  status_a=0
  wait "$pid_a" || status_a=$?
fi
# Host B's actor ends on the learner's stop, which crosses the tunnel.
status_b=timeout
if grasp_wait_for "$host_b_wait_s" "$pid_b"; then
  status_b=0
  wait "$pid_b" || status_b=$?
else
  grasp_stop_pids "$pid_b"  # its tunnel then writes its report
fi

failures=("${failures_early[@]}")
grasp_report host_a_exit_status "$status_a"
grasp_report host_b_exit_status "$status_b"
expected_a=0
[ -n "$fault" ] && expected_a=130  # stopped with SIGTERM once host B rejoined
[ "$status_a" = "$expected_a" ] || failures+=("host-a (the learner's) exit status $status_a, not $expected_a; see $logs/host-a.out")
if [ -n "$fault" ]; then
  # A cut longer than tunnel.remote_actor_timeout_s: the learner trained
  # on with host A's actor meanwhile. (A killed tunnel is back within
  # about 2 s; the learner may wait for host B's share that long.)
  if [ "$fault" = link-down ] && [ "${grasp_result[local_batches_during_fault]:-0}" = 0 ]; then
    failures+=("host-a's actor did not train on during the fault")
  fi
  [ "${grasp_result[remote_batches_after_fault]:-0}" -gt 0 ] || failures+=("host-b's actor did not rejoin after the fault")
fi
if [ "$status_b" != 0 ]; then
  failures+=("host-b exit status $status_b; see $logs/host-b.out")
  # What host B's actors last did, for a run whose folder is gone by the time anyone looks.
  for f in "$host_b_dir"/logs/actor-*.log; do
    [ -f "$f" ] && { echo "$grasp_script: the end of $f:"; tail -n 8 "$f"; } >&2
  done
fi

# Each host's tunnel report (`key value` lines; a restarted tunnel appends
# its own, read later, so the last report's values stand).
for host in a b; do
  dir="$run_dir"
  [ "$host" = b ] && dir="$host_b_dir"
  if [ -s "$dir/logs/tunnel.report" ]; then
    sed "s/^/host_${host}_tunnel_/" "$dir/logs/tunnel.report" >"$logs/tunnel-$host.out"
    grasp_report_lines <"$logs/tunnel-$host.out"
  else
    grasp_report "host_${host}_tunnel_link" none
  fi
done
[ "${grasp_result[host_b_tunnel_link]:-}" = connected ] ||
  failures+=("host-b's tunnel never reached host-a's: link ${grasp_result[host_b_tunnel_link]:-none}, cause ${grasp_result[host_b_tunnel_refusal_cause]:-none}")

# Batches per host, their latency and policy lag: verify-run's lines.
if grasp_verify_run --local-host host-a >"$logs/verify-run.out"; then
  grasp_report_lines <"$logs/verify-run.out"
  grasp_report verify_run ok
else
  cat "$logs/verify-run.out"
  grasp_report verify_run failed
  failures+=("verify-run failed")
fi
[ "${grasp_result[local_batches]:-0}" -gt 0 ] || failures+=("no batch from host-a's actor was used")
[ "${grasp_result[remote_batches]:-0}" -gt 0 ] || failures+=("no batch from host-b's actor was used")
[ "${grasp_result[remote_batches]:-0}" = 0 ] || [ "${grasp_result[remote_hosts]:-}" = host-b ] ||
  failures+=("batches of other hosts than host-b: ${grasp_result[remote_hosts]:-}")
[ "${grasp_result[unnamed_host_batches]:-1}" = 0 ] || failures+=("batches that name no host")
# Host B's actors are 1..N; verify-run lists them sorted (ids as numbers, id@host as text).
expected_ids="$(seq -s, 1 "$host_b_actors")"
expected_hosts="$({ echo 0@host-a; for ((i = 1; i <= host_b_actors; i++)); do echo "$i@host-b"; done; } | LC_ALL=C sort | paste -sd,)"
[ "${grasp_result[remote_batches]:-0}" = 0 ] || [ "${grasp_result[remote_actor_ids]:-}" = "$expected_ids" ] ||
  failures+=("host-b's batches name actor(s) ${grasp_result[remote_actor_ids]:-none}, not $expected_ids")
[ "${grasp_result[remote_batches]:-0}" = 0 ] || [ "${grasp_result[actor_hosts]:-}" = "$expected_hosts" ] ||
  failures+=("the batches name ${grasp_result[actor_hosts]:-no actor}, not $expected_hosts")
[ "${grasp_result[stop_reason]:-}" != "" ] || failures+=("no stop_reason: the run did not end")

two_hosts_cleanup
grasp_report namespaces_left "$(ip netns list | grep -c -e "^$ns_a\b" -e "^$ns_b\b" || true)"
grasp_report shm_files_left "$(grasp_shm_count)"
[ "${grasp_result[namespaces_left]}" = 0 ] || failures+=("namespaces left")
[ "${grasp_result[shm_files_left]}" = 0 ] || failures+=("files of the run left in /dev/shm")

if [ ${#failures[@]} -eq 0 ]; then
  echo "two_hosts ok"
else
  echo "two_hosts failed: $(IFS=';'; echo "${failures[*]}")"
  exit 1
fi
