#!/usr/bin/env bash
# Where one learner stops keeping up: N replay actors (`actor replay`, no
# physics) against one learner, per preset and lag mode.
#
#   deploy/scale.sh [--bin DIR] [--out DIR] [--actors "8 32 128"] [--presets "fast robust"]
#                   [--modes "sync vtrace"] [--iterations N] [--steps-per-s R] [--short]
#
# Per preset: a recording (a 2-iteration physics run of 1 actor with
# `--record`, DIR/<preset>.rec, kept and reused). Per cell (preset, mode,
# N): deploy/run_local.sh --replay with N actors for --iterations (default
# 10; --short: 2) iterations, each iteration one batch from every actor
# (ppo.samples_per_iteration = N x transport.transitions_per_batch,
# transport.max_actors raised to N), no evaluation during the run; mode
# sync is the preset's lag 0, vtrace is training.max_policy_lag = 2 with
# ppo.off_policy_correction = "vtrace". Then `learner bench --update-bound`
# with the same settings: the update alone, what a perfect transport would
# reach. One JSON line per cell on standard output (DIR/scale.jsonl too):
#   samples_per_s          samples trained on / the learner's iteration time
#   update_bound_samples_per_s, fraction_of_bound
#   collect_ms_mean        per iteration: the collect request to its last batch
#   update_ms_mean, publish_ms_mean (the weights broadcast)
#   batch_latency_ms_p50, _p99  from each batch's send to the learner's receipt
#   batches_stale, batches_lost, batches_rejected, replayed_batches
#   learner_peak_rss_kb
# All of them as `learner verify-run` reports them. A cell whose run fails
# fails the script (exit 1, its logs kept in DIR). --steps-per-s R paces
# each replay actor (0, the default: as fast as it can). Defaults: --out
# runs/scale-<time>; --bin DIR takes the binaries from DIR instead of
# building release ones.
set -euo pipefail
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=scale.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"
bin="" out="" actor_counts="8 32 128" presets="fast robust" modes="sync vtrace" iterations="" steps_per_s=0 short=0
grasp_own_flag() {
  [ $# -ge 2 ] || case "$1" in --out | --actors | --presets | --modes | --iterations | --steps-per-s) grasp_bad_usage "$1 needs a value" ;; esac
  case "$1" in
    --out) out="$2"; grasp_used=2 ;;
    --actors) actor_counts="$2"; grasp_used=2 ;;
    --presets) presets="$2"; grasp_used=2 ;;
    --modes) modes="$2"; grasp_used=2 ;;
    --iterations) grasp_positive_int "$1" "$2"; iterations="$2"; grasp_used=2 ;;
    --steps-per-s) steps_per_s="$2"; grasp_used=2 ;;
    --short) short=1 ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--bin" "$@"
for n in $actor_counts; do grasp_positive_int --actors "$n"; done
for m in $modes; do
  case "$m" in sync | vtrace) ;; *) grasp_bad_usage "--modes: '$m' is neither sync nor vtrace" ;; esac
done
for p in $presets; do
  [ -f "$repo/assets/config/$p.toml" ] || grasp_bad_usage "--presets: no assets/config/$p.toml"
done
[ -n "$iterations" ] || iterations=$([ "$short" = 1 ] && echo 2 || echo 10)
bin="$(grasp_bin_dir "$repo" "$bin")"
[ -n "$out" ] || out="$repo/runs/scale-$(date -u +%Y%m%dT%H%M%SZ)"
mkdir -p "$out"
out="$(cd "$out" && pwd)"
: >"$out/scale.jsonl"

# record PRESET: DIR/PRESET.rec, made once (1 physics actor, 2 iterations,
# no evaluation, a 10-episode final one).
record() {
  local preset="$1" file="$out/$1.rec"
  [ -s "$file" ] && return 0
  echo "$grasp_script: recording $preset (1 actor, 2 iterations) into $file" >&2
  if ! "$repo/deploy/run_local.sh" --bin "$bin" --config "$repo/assets/config/$preset.toml" --actors 1 --iterations 2 \
    --run-dir "$out/record-$preset" --record "$file" --set training.eval_every_iterations=0 \
    --set training.final_eval_episodes=10 >/dev/null 2>"$out/record-$preset.err"; then
    echo "$grasp_script: the recording run of $preset failed (logs in $out/record-$preset/logs):" >&2
    cat "$out/record-$preset.err" >&2
    exit 1
  fi
}

# cell PRESET MODE N: one JSON line.
cell() {
  local preset="$1" mode="$2" n="$3" config="$repo/assets/config/$1.toml" dir status=0 key value tpb max_actors
  local -A got=()
  dir="$out/$preset-$mode-$n"
  rm -rf "$dir"
  tpb="$("$bin/learner" config get transport.transitions_per_batch --config "$config")"
  max_actors="$("$bin/learner" config get transport.max_actors --config "$config")"
  [ "$n" -gt "$max_actors" ] && max_actors="$n"
  local sets=(--set "ppo.samples_per_iteration=$((n * tpb))" --set "transport.max_actors=$max_actors"
    --set training.eval_every_iterations=0 --set training.final_eval_episodes=10 --set training.render_timeout_s=0.1)
  if [ "$mode" = vtrace ]; then
    sets+=(--set training.max_policy_lag=2 --set 'ppo.off_policy_correction="vtrace"')
  fi
  "$repo/deploy/run_local.sh" --bin "$bin" --config "$config" --actors "$n" --iterations "$iterations" \
    --replay "$out/$preset.rec" --steps-per-s "$steps_per_s" --run-dir "$dir" "${sets[@]}" \
    >/dev/null 2>"$dir.err" || status=$?
  if [ "$status" = 0 ]; then
    "$bin/learner" verify-run --config "$config" --run-dir "$dir" >"$dir.verify" 2>>"$dir.err" || status=$?
  fi
  if [ "$status" != 0 ]; then
    {
      echo "$grasp_script: $preset $mode $n actors: the run or verify-run failed with status $status (kept in $dir):"
      cat "$dir.err"
      tail -n 20 "$dir/logs/learner.log" 2>/dev/null || true
    } >&2
    exit 1
  fi
  while read -r key value; do got[$key]="$value"; done <"$dir.verify"
  local bench_flags=(--update-bound --config "$config" "${sets[@]}")
  [ "$short" = 1 ] && bench_flags+=(--short)
  if ! got[update_bound]="$("$bin/learner" bench "${bench_flags[@]}" 2>>"$dir.err" |
    sed -n 's/.*"value": *\([0-9.e+-]*\).*/\1/p')" || [ -z "${got[update_bound]}" ]; then
    { echo "$grasp_script: $preset $mode $n actors: learner bench --update-bound failed:"; cat "$dir.err"; } >&2
    exit 1
  fi
  awk -v preset="$preset" -v mode="$mode" -v n="$n" -v it="${got[iterations]}" -v samples="$((n * tpb))" \
    -v steps="${got[env_steps]}" -v t="${got[iteration_s]}" -v c="${got[collect_s]}" -v u="${got[update_s]}" \
    -v p="${got[publish_s]}" -v bound="${got[update_bound]}" -v p50="${got[batch_latency_ms_p50]}" \
    -v p99="${got[batch_latency_ms_p99]}" -v stale="${got[batches_stale]}" -v lost="${got[batches_lost]}" \
    -v rejected="${got[batches_rejected]}" -v replayed="${got[replayed_batches]}" -v batches="${got[batches]}" \
    -v ids="${got[actor_ids]}" -v rss="${got[learner_peak_rss_kb]}" 'BEGIN {
      sps = steps / t
      printf "{\"preset\": \"%s\", \"mode\": \"%s\", \"actors\": %d, \"iterations\": %d, \"samples_per_iteration\": %d, ", preset, mode, n, it, samples
      printf "\"samples_per_s\": %.1f, \"update_bound_samples_per_s\": %.1f, \"fraction_of_bound\": %.3f, ", sps, bound, sps / bound
      printf "\"collect_ms_mean\": %.2f, \"update_ms_mean\": %.2f, \"publish_ms_mean\": %.3f, ", 1e3 * c / it, 1e3 * u / it, 1e3 * p / it
      printf "\"batch_latency_ms_p50\": %s, \"batch_latency_ms_p99\": %s, \"batches\": %d, \"actors_used\": %d, ", p50, p99, batches, ids
      printf "\"replayed_batches\": %d, \"batches_stale\": %d, \"batches_lost\": %d, \"batches_rejected\": %d, \"learner_peak_rss_kb\": %s}\n", replayed, stale, lost, rejected, rss
    }' | tee -a "$out/scale.jsonl"
  rm -rf "$dir"
}

start_s=$SECONDS
for preset in $presets; do
  record "$preset"
  for mode in $modes; do
    for n in $actor_counts; do cell "$preset" "$mode" "$n"; done
  done
done
echo "$grasp_script: done in $((SECONDS - start_s)) s: $out/scale.jsonl" >&2
