#!/usr/bin/env bash
# The report's question, answered with a sweep: success rate against the
# end effector's friction coefficient mu, and how each policy picks; and
# the same against the two knobs of the robot's control loop (speedj's
# acceleration bound, the delay from an observation to its action's effect).
#
#   deploy/sweep.sh [--out DIR] [--episodes N] [--seed N] [--knobs LIST]
#                   [--friction LIST] [--joint-acceleration-limit LIST]
#                   [--action-delay LIST] [--arm MODEL] [--bin DIR]
#
# For each knob of --knobs (default friction,joint_acceleration_limit,
# action_delay) and each of its series below, `actor sweep` runs N episodes
# (default 200) at every value of the knob's LIST, the same study seeds
# (--seed, default 0) at every value, and prints one JSON line per value.
# Defaults: mu 0.1,0.15,0.2,0.25,0.3,0.4,0.5,0.7,0.9,1.0; acceleration
# limit 5,10,20,40,80 rad/s^2 (0 = none, the presets' own); delay
# 0,0.008,0.016,0.025,0.035,0.05 s (4-35 ms is what UR's drivers report).
# DIR/sweep.jsonl (friction) and DIR/sweep_KNOB.jsonl (the others) collect
# them and `learner plot-sweep` draws each as DIR/sweep.png and
# DIR/sweep_KNOB.png. Two series run at a time (one per core).
#
#   scripted         the hand-designed controller, report's scene (fast.toml)
#   fast             assets/policies/fast.safetensors, report's scene (fast.toml)
#   scripted_robust  the controller on the robust preset's drawn scenes
#   robust           assets/policies/robust.safetensors on drawn scenes (robust.toml)
#   robust_fixed     the same policy on the report's scene (--fixed-scene; friction only)
#   robust_rtde      assets/policies/robust_rtde.safetensors, trained with the
#                    control loop drawn, on robust_rtde.toml's drawn scenes
#                    (the control knobs only; the knob's value replaces its
#                    drawn range, the other two stay drawn)
#
# --arm MODEL (torque_servo or velocity) runs every series on that arm
# model (`actor sweep --arm`, docs/simulation.md "The velocity-driven arm").
# Defaults: --out runs/sweep-<time>; --bin DIR takes the actor and learner
# binaries from DIR instead of building release ones.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=sweep.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"
out="" episodes=200 seed=0 bin="" arm=""
knobs="friction,joint_acceleration_limit,action_delay"
declare -A values=(
  [friction]="0.1,0.15,0.2,0.25,0.3,0.4,0.5,0.7,0.9,1.0"
  [joint_acceleration_limit]="5,10,20,40,80"
  [action_delay]="0,0.008,0.016,0.025,0.035,0.05"
)
grasp_own_flag() {
  [ $# -ge 2 ] || case "$1" in
    --out | --episodes | --knobs | --friction | --joint-acceleration-limit | --action-delay | --arm)
      grasp_bad_usage "$1 needs a value" ;;
  esac
  case "$1" in
    --out) out="$2"; grasp_used=2 ;;
    --episodes) episodes="$2"; grasp_used=2 ;;
    --knobs) knobs="$2"; grasp_used=2 ;;
    --friction) values[friction]="$2"; grasp_used=2 ;;
    --joint-acceleration-limit) values[joint_acceleration_limit]="$2"; grasp_used=2 ;;
    --action-delay) values[action_delay]="$2"; grasp_used=2 ;;
    --arm) arm="$2"; grasp_used=2 ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--seed --bin" "$@"
grasp_positive_int --episodes "$episodes"
[ -n "$seed" ] || seed=0
grasp_non_negative_int --seed "$seed"
case "$arm" in '' | torque_servo | velocity) ;; *) grasp_bad_usage "--arm: torque_servo or velocity, not '$arm'" ;; esac
bin_dir="$(grasp_bin_dir "$repo" "$bin")"
IFS=',' read -r -a knob_list <<<"$knobs"
for knob in "${knob_list[@]}"; do
  [ -n "${values[$knob]+set}" ] || grasp_bad_usage "--knobs: unknown knob '$knob' (expected friction, joint_acceleration_limit, action_delay)"
done
[ -n "$out" ] || out="$repo/runs/sweep-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"

configs="$repo/assets/config"
policies="$repo/assets/policies"
# label|config|policy|knobs it runs for|extra flag
series=(
  "scripted|$configs/fast.toml|scripted|friction joint_acceleration_limit action_delay|"
  "fast|$configs/fast.toml|$policies/fast.safetensors|friction joint_acceleration_limit action_delay|"
  "scripted_robust|$configs/robust.toml|scripted|friction joint_acceleration_limit action_delay|"
  "robust|$configs/robust.toml|$policies/robust.safetensors|friction joint_acceleration_limit action_delay|"
  "robust_fixed|$configs/robust.toml|$policies/robust.safetensors|friction|--fixed-scene"
  "robust_rtde|$configs/robust_rtde.toml|$policies/robust_rtde.safetensors|joint_acceleration_limit action_delay|"
)

# The file a knob's points go to: sweep.jsonl for friction (as before the
# other knobs), sweep_KNOB.jsonl for the others.
knob_file() { if [ "$1" = friction ]; then echo sweep; else echo "sweep_$1"; fi; }

run_series() {
  local knob="$1" label="$2" config="$3" policy="$4" flag="$5"
  local args=(sweep --config "$config" --policy "$policy" --label "$label"
    "--${knob//_/-}" "${values[$knob]}" --episodes "$episodes" --seed "$seed")
  [ -n "$flag" ] && args+=("$flag")
  [ -n "$arm" ] && args+=(--arm "$arm")
  "$bin_dir/actor" "${args[@]}" >"$out/$knob/$label.jsonl" 2>"$out/$knob/$label.log"
}

jobs=()
for knob in "${knob_list[@]}"; do
  mkdir -p "$out/$knob"
  for entry in "${series[@]}"; do
    IFS='|' read -r label _ _ for_knobs _ <<<"$entry"
    [[ " $for_knobs " == *" $knob "* ]] && jobs+=("$knob|$entry")
  done
done
echo "$grasp_script: ${#jobs[@]} series (knobs $knobs) x $episodes episodes per value, seed $seed, into $out/" >&2
start_s=$SECONDS
pids=() names=()
failed=0
for job in "${jobs[@]}"; do
  IFS='|' read -r knob label config policy _ flag <<<"$job"
  # Two at a time: wait for the oldest before a third starts.
  if [ "${#pids[@]}" -ge 2 ]; then
    wait "${pids[0]}" || { echo "$grasp_script: series ${names[0]} failed: see $out/${names[0]}.log" >&2; failed=1; }
    pids=("${pids[@]:1}") names=("${names[@]:1}")
  fi
  run_series "$knob" "$label" "$config" "$policy" "$flag" &
  pids+=($!) names+=("$knob/$label")
done
for i in "${!pids[@]}"; do
  wait "${pids[$i]}" || { echo "$grasp_script: series ${names[$i]} failed: see $out/${names[$i]}.log" >&2; failed=1; }
done
[ "$failed" = 0 ] || exit 1

for knob in "${knob_list[@]}"; do
  file="$out/$(knob_file "$knob")"
  : >"$file.jsonl"
  for entry in "${series[@]}"; do
    IFS='|' read -r label _ <<<"$entry"
    [ -f "$out/$knob/$label.jsonl" ] && cat "$out/$knob/$label.jsonl" >>"$file.jsonl"
  done
  "$bin_dir/learner" plot-sweep --input "$file.jsonl" --output "$file.png"
done
echo "$grasp_script: done in $((SECONDS - start_s)) s: $out/sweep*.jsonl, $out/sweep*.png" >&2
