#!/usr/bin/env bash
# The ceiling: which of the robust preset's final-evaluation draws can be
# picked at all, and how much of that the robust policy picks.
#
#   deploy/ceiling.sh [--config FILE] [--policy FILE] [--out DIR] [--tries N] [--episodes N] [--bin DIR]
#
# Runs `actor ceiling` (grasp_actor::ceiling): for each draw of the final
# evaluation of FILE (default assets/config/robust.toml; its
# training.final_eval_episodes held-out seeds, the same draws a training
# run's final evaluation judges), the scripted controller, then the policy
# (default assets/policies/robust.safetensors), then up to
# ceiling.tries_per_draw (or --tries N) searched open-loop schedules, until
# one picks the cuboid; the policy is also judged on every draw on its own.
# DIR/ceiling.jsonl holds one verdict per draw, DIR/ceiling.md the summary
# and the table by slice of the drawn ranges (also printed). --episodes N
# searches only the first N draws. Defaults: --out runs/ceiling-<time>;
# --bin DIR takes the actor binary from DIR instead of building a release one.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=ceiling.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"
config="$repo/assets/config/robust.toml"
policy="$repo/assets/policies/robust.safetensors"
out="" tries="" episodes="" bin=""
grasp_own_flag() {
  [ $# -ge 2 ] || case "$1" in --policy | --out | --tries | --episodes) grasp_bad_usage "$1 needs a value" ;; esac
  case "$1" in
    --policy) policy="$2"; grasp_used=2 ;;
    --out) out="$2"; grasp_used=2 ;;
    --tries) grasp_positive_int "$1" "$2"; tries="$2"; grasp_used=2 ;;
    --episodes) grasp_positive_int "$1" "$2"; episodes="$2"; grasp_used=2 ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--config --bin" "$@"
[ -f "$config" ] || { echo "$grasp_script: $config: no such config file" >&2; exit 2; }
[ -f "$policy" ] || { echo "$grasp_script: $policy: no such policy file" >&2; exit 2; }
bin_dir="$(grasp_bin_dir "$repo" "$bin")"
[ -n "$out" ] || out="$repo/runs/ceiling-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"

args=(ceiling --config "$config" --try-policy "$policy" --judge "$policy" --out "$out/ceiling.jsonl" --threads 2)
[ -n "$tries" ] && args+=(--tries "$tries")
[ -n "$episodes" ] && args+=(--episodes "$episodes")
echo "$grasp_script: searching the final evaluation's draws of $config into $out/" >&2
start_s=$SECONDS
"$bin_dir/actor" "${args[@]}" | tee "$out/ceiling.md"
echo "$grasp_script: done in $((SECONDS - start_s)) s: $out/ceiling.jsonl, $out/ceiling.md" >&2
