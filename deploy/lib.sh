# Sourced by the scripts in deploy/ that start runs: argument checks, the
# binaries, and removing a run's iceoryx2 files. Each function names the
# calling script ($grasp_script) in its messages.

# grasp_positive_int FLAG VALUE: exits 2 unless VALUE is a positive integer.
grasp_positive_int() {
  case "$2" in ''|*[!0-9]*|0) echo "$grasp_script: $1 must be a positive integer, got '$2'" >&2; exit 2 ;; esac
}

# grasp_non_negative_int FLAG VALUE: exits 2 unless VALUE is an integer >= 0.
grasp_non_negative_int() {
  case "$2" in ''|*[!0-9]*) echo "$grasp_script: $1 must be a non-negative integer, got '$2'" >&2; exit 2 ;; esac
}

# grasp_config_path FILE: prints FILE's absolute path; exits 2 if it is missing.
grasp_config_path() {
  [ -f "$1" ] || { echo "$grasp_script: $1: no such config file" >&2; exit 2; }
  echo "$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
}

# grasp_bin_dir REPO [DIR]: prints the folder of the learner and actor
# binaries: DIR if given, else the release build (built first unless
# GRASP_SKIP_BUILD is set; deploy/env.sh provides libtorch). Exits 2 if
# they are missing.
grasp_bin_dir() {
  local repo="$1" bin="${2:-}"
  if [ -z "$bin" ]; then
    # shellcheck source=deploy/env.sh
    source "$repo/deploy/env.sh"
    bin="${CARGO_TARGET_DIR:-$repo/target}/release"
    if [ -z "${GRASP_SKIP_BUILD:-}" ]; then
      echo "$grasp_script: building the release binaries (first use takes minutes)" >&2
      (cd "$repo" && cargo build --release --locked --bins >&2)
    fi
  fi
  [ -x "$bin/learner" ] && [ -x "$bin/actor" ] || { echo "$grasp_script: no learner/actor binaries in $bin" >&2; exit 2; }
  echo "$bin"
}

# grasp_iceoryx2_prefix CONFIG: the config's transport.iceoryx2_prefix.
grasp_iceoryx2_prefix() {
  sed -n 's/^iceoryx2_prefix *= *"\(.*\)"/\1/p' "$1" | head -1
}

# grasp_remove_run_files PREFIX RUN_ID: removes whatever of the run is left
# in /dev/shm and /tmp/iceoryx2 (call it once every process of the run ended).
grasp_remove_run_files() {
  rm -f /dev/shm/"$1$2"_* 2>/dev/null || true
  rm -rf /tmp/iceoryx2/*"$1$2"_* 2>/dev/null || true
}

# grasp_shm_count PREFIX RUN_ID: the run's files in /dev/shm.
grasp_shm_count() {
  (ls /dev/shm 2>/dev/null || true) | grep -c "^$1$2_" || true
}
