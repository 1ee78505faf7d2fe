#!/usr/bin/env bash
# Benchmarks that print numbers, one JSON object per line:
#   {"name": ..., "value": ..., "unit": ...}
#
#   deploy/bench.sh [--short] [--bin DIR] [NAME...]
#   deploy/bench.sh --list
#
# With no NAME, every line; with NAME..., only the named lines (and only the
# groups that make them run). --list prints the known line names, one per
# line, and exits. --short runs each line briefly (a few batches, one
# update, two iterations): that every line still runs, as the test command
# checks (tests/tests/bench_lines.rs); its numbers are not ones to quote.
# Builds (release) only the binaries the selected groups run, unless --bin
# DIR gives a folder that holds them. Speed targets are checked here, never
# by timed tests.
set -euo pipefail
cd "$(dirname "$0")/.."
repo="$(pwd)"
grasp_script=bench.sh
# shellcheck source=deploy/lib.sh
source deploy/lib.sh  # grasp_cpu_ticks

config="${GRASP_BENCH_CONFIG:-assets/config/report.toml}"
bin=""
short=0

# Each group: the lines it prints, the binaries it runs, and the command
# that prints them.
declare -A group_lines=(
  [sim]="physics_step_us control_step_us env_steps_per_s mujoco_physics_step_us"
  [velocity_arm]="velocity_arm_physics_step_us velocity_arm_control_step_us velocity_arm_env_steps_per_s mujoco_velocity_arm_physics_step_us"
  [ppo]="ppo_iteration_ms ppo_samples_per_s"
  [ipc]="ipc_batch_latency_us_p50 ipc_batch_latency_us_p99 uds_batch_latency_us_p50 wakeup_floor_us_p50 ipc_weights_1mib_us_p50 uds_weights_1mib_us_p50"
  [train]="train_env_steps_per_s"
  [remote]="remote_batch_latency_ms_p50 remote_batches_per_s"
  [tunnel]="tunnel_idle_cpu_percent"
  [replay]="replay_samples_per_s_8_actors replay_samples_per_s_32_actors replay_samples_per_s_128_actors learner_update_bound_samples_per_s"
  [peer]="env_steps_to_target peer_sb3_env_steps_to_target"
  [scale]="train_env_steps_per_s_1_actor train_env_steps_per_s_3_actors ppo_update_ms_1024_samples_1_threads ppo_update_ms_1024_samples_2_threads ppo_update_ms_4096_samples_1_threads ppo_update_ms_4096_samples_2_threads ppo_update_ms_16384_samples_1_threads ppo_update_ms_16384_samples_2_threads"
)
declare -A group_bins=(
  [sim]="actor"
  [velocity_arm]="actor"
  [ppo]="learner"
  [ipc]="ipc-bench"
  [train]="actor learner"
  [remote]="actor learner grasp-tunnel"
  [tunnel]="grasp-tunnel"
  [replay]="actor learner"
  [peer]="actor learner"
  [scale]="actor learner"
)
group_order=(sim velocity_arm ppo ipc train remote tunnel replay peer scale)
group_command() {
  local short_flag=()
  [ "$short" = 1 ] && short_flag=(--short)
  case "$1" in
    sim) sim_bench ;;
    velocity_arm) sim_bench velocity ;;
    ppo) "$bin/learner" bench --config "$config" "${short_flag[@]}" ;;
    ipc) "$bin/ipc-bench" "${short_flag[@]}" ;;
    train) train_bench 2 train_env_steps_per_s ;;
    remote) remote_bench ;;
    tunnel) tunnel_idle_bench ;;
    replay) replay_bench ;;
    peer) peer_bench ;;
    scale)
      train_bench 1 train_env_steps_per_s_1_actor
      train_bench 3 train_env_steps_per_s_3_actors
      "$bin/learner" bench --scaling --config assets/config/robust.toml "${short_flag[@]}"
      ;;
  esac
}

# The iterations of a training line: 20, or 2 with --short.
train_iterations() {
  if [ "$short" = 1 ]; then echo 2; else echo 20; fi
}

# Seconds each physics line measures: 5, or 0.05 with --short.
sim_seconds() {
  if [ "$short" = 1 ]; then echo 0.05; else echo 5; fi
}

# sim_bench [ARM]: actor bench's lines, then mujoco_physics_step_us: MuJoCo
# stepping the same scene (deploy/peer/mujoco_step.py, from the same
# config) from the state actor bench measured in (--hold-state). MuJoCo that
# cannot be installed fails the line (exit 1), with deploy/peer/mujoco.sh's
# reason on stderr. ARM (torque_servo or velocity; default the config's
# physics.arm) replaces the arm model on both sides; the binaries name the
# lines after it.
sim_bench() {
  local dir site arm_flag=()
  [ -n "${1:-}" ] && arm_flag=(--arm "$1")
  dir="$(mktemp -d)"
  "$bin/actor" bench --config "$config" --seconds "$(sim_seconds)" --hold-state "$dir/hold.json" "${arm_flag[@]}"
  if ! site="$(deploy/peer/mujoco.sh)"; then
    echo "bench.sh: mujoco_physics_step_us: cannot install MuJoCo (deploy/peer/mujoco.sh above says why; it needs python3 3.11 to 3.14 with pip, and PyPI)" >&2
    rm -rf "$dir"
    exit 1
  fi
  PYTHONPATH="$site" python3 -S deploy/peer/mujoco_step.py --config "$config" --seconds "$(sim_seconds)" \
    --hold-state "$dir/hold.json" "${arm_flag[@]}"
  rm -rf "$dir"
}

# train_bench ACTORS NAME: the line NAME (train_env_steps_per_s for 2
# actors; _1_actor, _3_actors in the scale group): deploy/run_local.sh with
# ACTORS actors on the fast preset for a fixed 20 iterations; env steps
# trained on / the learner's iteration time (collect + update + publish; the
# periodic evaluations are not counted), both as `learner verify-run`
# reports them. Where the learner's time went goes to stderr. A failed
# training run fails the benchmark (exit 1, the learner's log tail on
# stderr, the run kept for a look): no number comes from it.
train_bench() {
  local actors="$1" name="$2" dir status=0 key value
  local -A got=()
  dir="$(mktemp -d)"
  deploy/run_local.sh --bin "$bin" --actors "$actors" --config assets/config/fast.toml \
    --iterations "$(train_iterations)" --run-dir "$dir/run" >/dev/null 2>"$dir/run_local.err" || status=$?
  if [ "$status" = 0 ]; then
    "$bin/learner" verify-run --config assets/config/fast.toml --run-dir "$dir/run" \
      >"$dir/verify.out" 2>>"$dir/run_local.err" || status=$?
  fi
  if [ "$status" != 0 ]; then
    {
      echo "bench.sh: train: deploy/run_local.sh or verify-run failed with status $status:"
      cat "$dir/run_local.err"
      echo "bench.sh: train: the last lines of the learner's log ($dir/run/logs/learner.log, kept):"
      tail -n 20 "$dir/run/logs/learner.log" 2>/dev/null || true
    } >&2
    exit 1
  fi
  while read -r key value; do got[$key]="$value"; done <"$dir/verify.out"
  printf '{"name": "%s", "value": %s, "unit": "steps/s"}\n' "$name" \
    "$(awk -v s="${got[env_steps]}" -v t="${got[iteration_s]}" 'BEGIN { printf "%.1f", s / t }')"
  echo "train bench ($name): ${got[iterations]} iterations, ${got[env_steps]} steps; learner: collect ${got[collect_s]} s" \
    "(waiting for the actors), update ${got[update_s]} s, of ${got[iteration_s]} s" >&2
  rm -rf "$dir"
}

# remote_bench: deploy/two_hosts.sh (root; two namespaced hosts, one actor
# each, the fast preset, 20 iterations): remote_batch_latency_ms_p50, a
# 256-transition batch from host B's actor to the learner on host A (from
# the actor's send to the learner's receive, both tunnels included), and
# remote_batches_per_s, host B's batches used per second of the learner's
# iteration time: both as `learner verify-run --local-host host-a` printed
# them (two_hosts.sh passes its lines on). A failed run fails the benchmark
# (exit 1).
remote_bench() {
  local dir status=0 key value
  local -A got=()
  dir="$(mktemp -d)"
  # --short: 12 iterations, not 2, so host B's actor joins before the end.
  local iterations=20
  [ "$short" = 1 ] && iterations=12
  deploy/two_hosts.sh --bin "$bin" --config assets/config/fast.toml --iterations "$iterations" --run-dir "$dir/run" \
    >"$dir/two_hosts.out" 2>"$dir/two_hosts.err" || status=$?
  if [ "$status" != 0 ]; then
    { echo "bench.sh: remote: deploy/two_hosts.sh failed with status $status (run kept in $dir):"; cat "$dir/two_hosts.out" "$dir/two_hosts.err"; } >&2
    exit 1
  fi
  while read -r key value; do got[$key]="$value"; done <"$dir/two_hosts.out"
  if [ "${got[remote_batches]:-0}" = 0 ]; then
    echo "bench.sh: remote: no batch of host B's was used (run kept in $dir)" >&2
    exit 1
  fi
  printf '{"name": "remote_batch_latency_ms_p50", "value": %s, "unit": "ms"}\n' "${got[remote_batch_latency_ms_p50]}"
  printf '{"name": "remote_batches_per_s", "value": %s, "unit": "batches/s"}\n' "${got[remote_batches_per_s]}"
  echo "remote bench: ${got[iterations]} iterations; ${got[remote_batches]} of ${got[batches]} batches from host B; local batch latency p50 ${got[local_batch_latency_ms_p50]} ms" >&2
  rm -rf "$dir"
}

# tunnel_idle_bench: tunnel_idle_cpu_percent: two grasp-tunnels on loopback
# (the fast preset; one listening on a free port, one connecting to it: a
# zenoh link, each of its own run id, since two tunnels of one run on one
# host would share its services), idle (no learner, no actor), measured for
# 30 s (--short: 2 s) after 3 s to settle: their CPU time (user + system,
# /proc/PID/stat) over the window in percent of one core, the mean of the
# two. A tunnel that does not start fails the line (exit 1).
# replay_bench: deploy/scale.sh on the fast preset, synchronous, with 8, 32
# and 128 replay actors (`actor replay`, no physics; each iteration one
# 256-step batch from every actor): replay_samples_per_s_<N>_actors, the
# samples the learner trained on per second of its iteration time, and
# learner_update_bound_samples_per_s, its update alone at the 128-actor
# cell's size (what a perfect transport would reach). The cells' other
# numbers (latencies, broadcast, collect, stale and lost batches, RSS) go to
# stderr; docs/scale.md has them all. A failed cell fails the benchmark.
replay_bench() {
  local dir line n
  dir="$(mktemp -d)"
  deploy/scale.sh --bin "$bin" --out "$dir" --presets fast --modes sync --actors "8 32 128" \
    $([ "$short" = 1 ] && echo --short) >"$dir/cells.jsonl" 2>"$dir/scale.err" || {
    { echo "bench.sh: replay: deploy/scale.sh failed (kept in $dir):"; cat "$dir/scale.err"; } >&2
    exit 1
  }
  for n in 8 32 128; do
    line="$(grep "\"actors\": $n," "$dir/cells.jsonl")"
    printf '{"name": "replay_samples_per_s_%s_actors", "value": %s, "unit": "samples/s"}\n' "$n" \
      "$(sed -n 's/.*"samples_per_s": \([0-9.]*\).*/\1/p' <<<"$line")"
    echo "replay bench ($n actors): $line" >&2
  done
  printf '{"name": "learner_update_bound_samples_per_s", "value": %s, "unit": "samples/s"}\n' \
    "$(sed -n 's/.*"update_bound_samples_per_s": \([0-9.]*\).*/\1/p' <<<"$line")"
  rm -rf "$dir"
}

# peer_bench: env_steps_to_target, our PPO's env steps to the fast preset's
# target (deploy/run_local.sh, 2 actors, as `learner verify-run` reports the
# run), and peer_sb3_env_steps_to_target, Stable-Baselines3's PPO on the same
# task, target and evaluation seeds (deploy/peer/sb3_ppo.py on grasp_env, the
# fast preset's hyper-parameters where SB3 has them): each the median over
# training seeds 1, 2, 3. A seed that did not reach the target counts as
# never reaching it; when the median one did not, the line's value is the
# env steps its whole run took and "reached" is false. Every seed's run
# (wall time to the target, final evaluation on the held-out seeds) goes to
# stderr and, as JSON, into the line's "runs". --short: seed 1, 2 iterations
# each (the target is not reached). SB3 and PyTorch come from
# deploy/peer/sb3.sh (about 2.4 GB the first time); one that cannot be
# installed, or a failed run, fails the benchmark (exit 1).
peer_bench() {
  local dir seeds=(1 2 3) iter_flag=() short_flag=() profile=release site s status=0 key value
  local -A got=()
  [ "$short" = 1 ] && { seeds=(1); iter_flag=(--iterations 2); short_flag=(--short); }
  [ "$(basename "$bin")" = debug ] && profile=dev
  dir="$(mktemp -d)"
  if ! site="$(deploy/python.sh --unpacked --profile "$profile"):$(deploy/peer/sb3.sh)"; then
    echo "bench.sh: peer: cannot build grasp_env or install Stable-Baselines3 (deploy/python.sh or deploy/peer/sb3.sh above says why)" >&2
    exit 1
  fi
  for s in "${seeds[@]}"; do
    deploy/run_local.sh --bin "$bin" --actors 2 --config assets/config/fast.toml --seed "$s" "${iter_flag[@]}" \
      --run-dir "$dir/run$s" >/dev/null 2>"$dir/run_local.err" || status=$?
    [ "$status" = 0 ] && { "$bin/learner" verify-run --config assets/config/fast.toml --run-dir "$dir/run$s" \
      >"$dir/verify$s.out" 2>>"$dir/run_local.err" || status=$?; }
    [ "$status" = 0 ] || { echo "bench.sh: peer: our run of seed $s failed with status $status (kept in $dir):"; cat "$dir/run_local.err"; } >&2
    [ "$status" = 0 ] || exit 1
    got=()
    while read -r key value; do got[$key]="$value"; done <"$dir/verify$s.out"
    printf '{"seed": %s, "reached": %s, "env_steps": %s, "time_to_target_s": %s, "wall_iterations_s": %s, "final_eval_success": %s}\n' \
      "$s" "$([ "${got[stop_reason]}" = '"target_reached"' ] && echo true || echo false)" "${got[env_steps]}" \
      "${got[time_to_target_s]}" "${got[iteration_s]}" "${got[final_eval_success_rate]}" >>"$dir/ours.jsonl"
    PYTHONPATH="$site" python3 -S deploy/peer/sb3_ppo.py --config assets/config/fast.toml --seed "$s" "${short_flag[@]}" \
      >>"$dir/sb3.jsonl" 2>"$dir/sb3.err" || {
      { echo "bench.sh: peer: deploy/peer/sb3_ppo.py seed $s failed (kept in $dir):"; cat "$dir/sb3.err"; } >&2
      exit 1
    }
  done
  python3 -S - "$dir/ours.jsonl" "$dir/sb3.jsonl" <<'PY'
import json, sys
def line(name, runs, steps, reached):
    # Not reached counts as never: sorted after every seed that did.
    ranked = sorted(runs, key=lambda r: (not reached(r), steps(r)))
    mid = ranked[len(ranked) // 2]
    print(json.dumps({"name": name, "value": steps(mid), "unit": "env steps", "reached": reached(mid),
                      "median_of_seeds": [r["seed"] for r in runs], "runs": runs}))
    for r in runs:
        print(f"peer bench ({name}): {json.dumps(r)}", file=sys.stderr)
ours = [json.loads(l) for l in open(sys.argv[1])]
sb3 = [json.loads(l) for l in open(sys.argv[2])]
line("env_steps_to_target", ours, lambda r: r["env_steps"], lambda r: r["reached"])
for r in sb3:
    r.pop("hyper_parameters", None)
line("peer_sb3_env_steps_to_target", sb3,
     lambda r: r["env_steps_to_target"] if r["env_steps_to_target"] is not None else r["env_steps"],
     lambda r: r["env_steps_to_target"] is not None)
PY
  rm -rf "$dir"
}

tunnel_idle_bench() {
  local dir run port seconds=30 t pid_a pid_b ticks_a ticks_b hz
  [ "$short" = 1 ] && seconds=2
  dir="$(mktemp -d)"
  run="tunnelidle$$"
  port=$((20000 + RANDOM % 20000))
  hz="$(getconf CLK_TCK)"
  "$bin/grasp-tunnel" --config assets/config/fast.toml --run-id "${run}a" --listen "tcp/127.0.0.1:$port" \
    --ready-file "$dir/a.ready" >"$dir/a.report" 2>"$dir/a.log" &
  pid_a=$!
  for ((t = 0; t < 300; t++)); do [ -s "$dir/a.ready" ] && break; sleep 0.1; done
  "$bin/grasp-tunnel" --config assets/config/fast.toml --run-id "${run}b" --connect "tcp/127.0.0.1:$port" \
    --ready-file "$dir/b.ready" >"$dir/b.report" 2>"$dir/b.log" &
  pid_b=$!
  for ((t = 0; t < 300; t++)); do [ -s "$dir/b.ready" ] && break; sleep 0.1; done
  if ! [ -s "$dir/a.ready" ] || ! [ -s "$dir/b.ready" ]; then
    kill -TERM "$pid_a" "$pid_b" 2>/dev/null || true
    { echo "bench.sh: tunnel: a tunnel did not start (logs kept in $dir):"; cat "$dir/a.log" "$dir/b.log"; } >&2
    exit 1
  fi
  sleep 3
  ticks_a=$(grasp_cpu_ticks "$pid_a") ticks_b=$(grasp_cpu_ticks "$pid_b")
  sleep "$seconds"
  ticks_a=$(($(grasp_cpu_ticks "$pid_a") - ticks_a)) ticks_b=$(($(grasp_cpu_ticks "$pid_b") - ticks_b))
  kill -TERM "$pid_a" "$pid_b" 2>/dev/null || true
  wait "$pid_a" "$pid_b" 2>/dev/null || true
  printf '{"name": "tunnel_idle_cpu_percent", "value": %s, "unit": "%%"}\n' \
    "$(awk -v a="$ticks_a" -v b="$ticks_b" -v hz="$hz" -v s="$seconds" 'BEGIN { printf "%.2f", 100 * (a + b) / 2 / hz / s }')"
  echo "tunnel idle bench: $seconds s; listening tunnel $ticks_a ticks, connecting tunnel $ticks_b ticks (of $hz per s); their reports: $(tr '\n' ' ' <"$dir/b.report")" >&2
  rm -rf "$dir"
}

# only_wanted NAME...: the benchmark lines on stdin whose name is one of
# NAME... (each line is one JSON object whose first field is its name).
only_wanted() {
  local line name
  while IFS= read -r line; do
    [[ "$line" =~ ^\{\"name\":\ ?\"([a-z0-9_]+)\" ]] || { echo "bench.sh: not a benchmark line: $line" >&2; exit 1; }
    name="${BASH_REMATCH[1]}"
    for w in "$@"; do
      if [ "$w" = "$name" ]; then printf '%s\n' "$line"; break; fi
    done
  done
}

known=" "
for g in "${group_order[@]}"; do known+="${group_lines[$g]} "; done
wanted=()
while [ $# -gt 0 ]; do
  case "$1" in
    --list) for name in $known; do echo "$name"; done; exit 0 ;;
    --short) short=1 ;;
    --bin)
      [ $# -ge 2 ] || { echo "bench.sh: --bin needs a folder" >&2; exit 2; }
      bin="$2"
      shift
      ;;
    -h | --help) sed -n '2,/^set -e/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2; exit 0 ;;
    -*) echo "bench.sh: unknown flag '$1' (see deploy/bench.sh --help)" >&2; exit 2 ;;
    *)
      case "$known" in
        *" $1 "*) wanted+=("$1") ;;
        *) echo "bench.sh: unknown benchmark line '$1'; known:$known" >&2; exit 2 ;;
      esac
      ;;
  esac
  shift
done

selected=()
for g in "${group_order[@]}"; do
  if [ ${#wanted[@]} -eq 0 ]; then selected+=("$g"); continue; fi
  for name in "${wanted[@]}"; do
    case " ${group_lines[$g]} " in *" $name "*) selected+=("$g"); break ;; esac
  done
done

# The binaries the selected groups run: built (release) unless --bin gave them.
needed=()
for g in "${selected[@]}"; do
  for b in ${group_bins[$g]}; do
    case " ${needed[*]} " in *" $b "*) ;; *) needed+=("$b") ;; esac
  done
done
if [ -z "$bin" ]; then
  # shellcheck source=deploy/env.sh
  source deploy/env.sh
  bin="${CARGO_TARGET_DIR:-target}/release"
  build_flags=()
  for b in "${needed[@]}"; do build_flags+=(--bin "$b"); done
  echo "bench.sh: building ${needed[*]} (release)" >&2
  cargo build --release --locked --workspace "${build_flags[@]}" >&2
else
  # shellcheck source=deploy/env.sh
  source deploy/env.sh
fi
for b in "${needed[@]}"; do
  [ -x "$bin/$b" ] || { echo "bench.sh: no $b binary in $bin" >&2; exit 2; }
done
bin="$(cd "$bin" && pwd)"

for g in "${selected[@]}"; do
  if [ ${#wanted[@]} -eq 0 ]; then
    group_command "$g"
  else
    group_command "$g" | only_wanted "${wanted[@]}"
  fi
done
