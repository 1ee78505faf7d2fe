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
  [sim]="physics_step_us control_step_us env_steps_per_s"
  [ppo]="ppo_iteration_ms ppo_samples_per_s"
  [ipc]="ipc_batch_latency_us_p50 ipc_batch_latency_us_p99 uds_batch_latency_us_p50 ipc_weights_1mib_us_p50 uds_weights_1mib_us_p50"
)
group_order=(sim ppo ipc)
group_command() {
  case "$1" in
    sim) "$bin/actor" bench --config "$config" ;;
    ppo) "$bin/learner" bench --config "$config" ;;
    ipc) "$bin/ipc-bench" ;;
  esac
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
    pattern=$(printf '"name": *"%s"|' "${wanted[@]}")
    group_command "$g" | grep -E "${pattern%|}" || true
  fi
done
