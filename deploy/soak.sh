#!/usr/bin/env bash
# A long training run that watches for leaks: resident memory of every
# process, open file descriptors, the run's files in /dev/shm and /tmp/iceoryx2.
#
#   deploy/soak.sh [--minutes M] [--actors N] [--config FILE] [--run-dir DIR]
#                  [--interval S] [--bin DIR]
#
# Defaults: 10 minutes, 4 actors, assets/config/fast.toml (run with
# --iterations 1000000 and --target-success-rate 2 so it trains the whole
# time), a sample every 5 s.
# The first fifth of the time is warm-up; the median of the last tenth of
# the samples, against that of the first tenth after warm-up, must show
# resident memory grown by less than 5 % in every process, no more file
# descriptors, and no more shared-memory or iceoryx2 files (peaks printed). Then SIGTERM ends the run: nothing
# may be left in /dev/shm. Every sample goes to DIR/soak.tsv; the numbers
# are printed as `key value` lines, the last `soak ok` or `soak FAILED: why`
# (exit status 0 or 1). --bin takes the binaries from DIR instead of
# building release ones.
set -euo pipefail
umask 077
repo="$(cd "$(dirname "$0")/.." && pwd)"
grasp_script=soak.sh
# shellcheck source=deploy/lib.sh
source "$repo/deploy/lib.sh"

minutes=10
actors=4
config="$repo/assets/config/fast.toml"
run_dir=""
interval=5
bin=""
usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) minutes="${2:?--minutes needs a number}"; shift 2 ;;
    --actors) actors="${2:?--actors needs a number}"; shift 2 ;;
    --config) config="${2:?--config needs a file}"; shift 2 ;;
    --run-dir) run_dir="${2:?--run-dir needs a folder}"; shift 2 ;;
    --interval) interval="${2:?--interval needs seconds}"; shift 2 ;;
    --bin) bin="${2:?--bin needs a folder}"; shift 2 ;;
    -h|--help) usage ;;
    *) echo "soak.sh: unknown argument '$1'" >&2; usage ;;
  esac
done
grasp_positive_int --actors "$actors"
case "$minutes" in ''|*[!0-9.]*) echo "soak.sh: --minutes must be a number, got '$minutes'" >&2; exit 2 ;; esac
case "$interval" in ''|*[!0-9.]*) echo "soak.sh: --interval must be a number of seconds, got '$interval'" >&2; exit 2 ;; esac
config="$(grasp_config_path "$config")"
if [ -z "$run_dir" ]; then run_dir="$repo/runs/soak-$(date -u +%Y%m%d-%H%M%S)"; fi
mkdir -p "$run_dir/logs"
run_dir="$(cd "$run_dir" && pwd)"
logs="$run_dir/logs"
bin="$(grasp_bin_dir "$repo" "$bin")"

prefix="$(grasp_iceoryx2_prefix "$config")"
run_id="soak-$(date -u +%H%M%S)-$$"
declare -a pids names
cleanup() {
  trap - INT TERM EXIT
  local pid
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; done
  grasp_remove_run_files "$prefix" "$run_id"
}
trap 'echo "soak.sh: interrupted" >&2; cleanup; exit 130' INT TERM
trap cleanup EXIT

echo "soak.sh: run $run_id, $actors actors, $minutes min, config $config, samples in $run_dir/soak.tsv" >&2
"$bin/learner" --log-format json train --config "$config" --run-dir "$run_dir" --run-id "$run_id" \
  --progress json --iterations 1000000 --target-success-rate 2 >"$logs/progress.txt" 2>"$logs/learner.log" &
pids=($!) names=(learner)
for ((i = 0; i < actors; i++)); do
  "$bin/actor" --log-format json run --config "$config" --run-id "$run_id" --actor-id "$i" \
    >"$logs/actor-$i.json" 2>"$logs/actor-$i.log" &
  pids+=($!) names+=("actor-$i")
done

shm_count() { grasp_shm_count "$prefix" "$run_id"; }
iox_count() { (find /tmp/iceoryx2 -name "*${prefix}${run_id}_*" 2>/dev/null || true) | wc -l; }
rss_kb() { awk '$1 == "VmRSS:" { print $2 }' "/proc/$1/status" 2>/dev/null || echo 0; }
fd_count() { (ls "/proc/$1/fd" 2>/dev/null || true) | wc -l; }

tsv="$run_dir/soak.tsv"
{ printf 't_s\tprocess\trss_kb\tfds\tshm_files\tiox_files\n'; } >"$tsv"
start=$(date +%s.%N)
end=$(awk -v s="$start" -v m="$minutes" 'BEGIN { printf "%.3f", s + m * 60 }')
while awk -v e="$end" -v n="$(date +%s.%N)" 'BEGIN { exit !(n < e) }'; do
  sleep "$interval"
  t=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN { printf "%.1f", n - s }')
  shm=$(shm_count) iox=$(iox_count)
  for k in "${!pids[@]}"; do
    kill -0 "${pids[$k]}" 2>/dev/null || { echo "soak FAILED: ${names[$k]} ended during the soak (see $logs)"; exit 1; }
    printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$t" "${names[$k]}" "$(rss_kb "${pids[$k]}")" "$(fd_count "${pids[$k]}")" "$shm" "$iox" >>"$tsv"
  done
done
iterations=$(wc -l <"$run_dir/metrics.jsonl" 2>/dev/null || echo 0)

# A clean stop: SIGTERM to the learner, which stops the actors.
kill -TERM "${pids[0]}"
for ((t = 0; t < 600; t++)); do
  alive=0
  for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
  [ "$alive" = 0 ] && break
  sleep 0.1
done
shm_after_stop=$(shm_count)

echo "soak_minutes $minutes"
echo "actors $actors"
echo "iterations $iterations"
python3 - "$tsv" "$shm_after_stop" <<'PY'
import statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1])][1:]
shm_after_stop = int(sys.argv[2])
times = sorted({float(r[0]) for r in rows})
if len(times) < 6:
    print("soak FAILED: too few samples (%d); run longer" % len(times)); sys.exit(1)
total = times[-1]
warm = total / 5
after = [t for t in times if t >= warm]
head = set(after[: max(1, len(after) // 10)])
tail = set(after[-max(1, len(after) // 10):])
failures = []
by_process = {}
for r in rows:
    by_process.setdefault(r[1], []).append((float(r[0]), int(r[2]), int(r[3]), int(r[4]), int(r[5])))
growth_max, growth_who = -1e9, ""
for name, samples in sorted(by_process.items()):
    base = statistics.median(s[1] for s in samples if s[0] in head)
    final = statistics.median(s[1] for s in samples if s[0] in tail)
    growth = 100.0 * (final - base) / base
    fd_base = statistics.median(s[2] for s in samples if s[0] in head)
    fd_final = statistics.median(s[2] for s in samples if s[0] in tail)
    fd_max = max(s[2] for s in samples if s[0] >= warm)
    print(f"{name}_rss_kb_after_warmup {base:.0f}")
    print(f"{name}_rss_kb_final {final:.0f}")
    print(f"{name}_rss_growth_percent {growth:.2f}")
    print(f"{name}_fds_after_warmup {fd_base:.0f}")
    print(f"{name}_fds_final {fd_final:.0f}")
    print(f"{name}_fds_max {fd_max}")
    if growth >= 5.0:
        failures.append(f"{name}'s resident memory grew {growth:.1f} %")
    if fd_final > fd_base:
        failures.append(f"{name}'s file descriptors grew from {fd_base:.0f} to {fd_final:.0f}")
    if growth > growth_max:
        growth_max, growth_who = growth, name
print(f"rss_growth_percent_max {growth_max:.2f}")
samples = [s for v in by_process.values() for s in v]
for column, key in ((3, "shm_files"), (4, "iox_files")):
    base = statistics.median(s[column] for s in samples if s[0] in head)
    final = statistics.median(s[column] for s in samples if s[0] in tail)
    peak = max(s[column] for s in samples if s[0] >= warm)
    print(f"{key}_after_warmup {base:.0f}")
    print(f"{key}_final {final:.0f}")
    print(f"{key}_max {peak}")
    if final > base:
        failures.append(f"{key} grew from {base:.0f} to {final:.0f}")
print(f"shm_files_after_stop {shm_after_stop}")
if shm_after_stop:
    failures.append(f"{shm_after_stop} shared-memory files left after the stop")
print("samples %d" % len(times))
if failures:
    print("soak FAILED: " + "; ".join(failures)); sys.exit(1)
print("soak ok")
PY
