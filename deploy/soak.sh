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
# descriptors, and no more shared-memory or iceoryx2 files (peaks printed).
# Then SIGTERM ends the run: nothing may be left in /dev/shm, and `learner
# verify-run` must pass (its lines are printed). Every sample goes to DIR/soak.tsv; the numbers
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
run_dir="" bin=""
interval=5
grasp_own_flag() {
  case "$1" in
    --minutes | --interval)
      [ $# -ge 2 ] || grasp_bad_usage "$1 needs a number"
      case "$2" in '' | *[!0-9.]*) grasp_bad_usage "$1 must be a number, got '$2'" ;; esac
      printf -v "${1#--}" '%s' "$2"
      grasp_used=2
      ;;
    *) return 1 ;;
  esac
}
grasp_parse_flags "--actors --config --run-dir --bin" "$@"
grasp_check_flags
grasp_setup_run soak soak-

echo "soak.sh: run $run_id, $actors actors, $minutes min, config $config, samples in $run_dir/soak.tsv" >&2
grasp_start_learner --progress json --iterations 1000000 --target-success-rate 2
pids=("$grasp_learner_pid") names=(learner)
for ((i = 0; i < actors; i++)); do
  grasp_start_actor "$i"
  pids+=("${grasp_actor_pid[i]}") names+=("actor-$i")
done

rss_kb() { awk '$1 == "VmRSS:" { print $2 }' "/proc/$1/status" 2>/dev/null || echo 0; }
fd_count() { (ls "/proc/$1/fd" 2>/dev/null || true) | wc -l; }

tsv="$run_dir/soak.tsv"
{ printf 't_s\tprocess\trss_kb\tfds\tshm_files\tiox_files\n'; } >"$tsv"
start=$(date +%s.%N)
end=$(awk -v s="$start" -v m="$minutes" 'BEGIN { printf "%.3f", s + m * 60 }')
while awk -v e="$end" -v n="$(date +%s.%N)" 'BEGIN { exit !(n < e) }'; do
  sleep "$interval"
  t=$(awk -v s="$start" -v n="$(date +%s.%N)" 'BEGIN { printf "%.1f", n - s }')
  shm=$(grasp_shm_count) iox=$(grasp_iox_count)
  for k in "${!pids[@]}"; do
    grasp_alive "${pids[$k]}" || { echo "soak FAILED: ${names[$k]} ended during the soak (see $logs)"; exit 1; }
    printf '%s\t%s\t%s\t%s\t%s\t%s\n' "$t" "${names[$k]}" "$(rss_kb "${pids[$k]}")" "$(fd_count "${pids[$k]}")" "$shm" "$iox" >>"$tsv"
  done
done
# A clean stop: SIGTERM to the learner, which stops the actors.
kill -TERM "$grasp_learner_pid"
grasp_wait_for 60 "${pids[@]}" || true
shm_after_stop=$(grasp_shm_count)

echo "soak_minutes $minutes"
echo "actors $actors"
# The run's iterations and its consistency, from verify-run.
grasp_verify_run || { echo "soak FAILED: verify-run found the run inconsistent (see above)"; exit 1; }
# The verdict on the samples: learner soak-check (grasp_learner::soak).
"$bin/learner" soak-check --samples "$tsv" --shm-after-stop "$shm_after_stop"
