# shellcheck shell=bash
# Sourced by the scripts in deploy/ that provide a pinned download in a
# per-user cache and print its folder (libtorch.sh, tensorboard.sh,
# peer/mujoco.sh). The folders are ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/NAME.
#
# The caller sets `grasp_script` (its name, for messages) before sourcing,
# and `set -euo pipefail`. The contract the callers keep: the folder, and
# nothing else, goes to stdout; progress and errors go to stderr, each
# message starting with "$grasp_script: ". Guarantees:
# - Reused when complete: a folder is complete once it holds its marker
#   (.grasp-KIND-complete), which is written last, before the rename; a
#   complete folder is printed at once, without the lock or any download.
# - Safe to interrupt: the work happens in a temporary folder next to the
#   cache (.NAME.tmp.XXXXXX), removed by an EXIT trap (on success, on a
#   failure, on SIGINT/SIGTERM); one left by a run killed outright is debris,
#   removed by the next run that takes the lock. Only a complete folder is
#   renamed into place, so a half-made one is never printed.
# - Safe to run concurrently: runs for the same NAME take a lock
#   (.NAME.lock, flock on fd 9, held until the script exits) and look for the
#   marker again once they hold it, so one installs and the others reuse.
#
# The functions exit the calling script (status 0 with the folder printed,
# or 1 with a message): call them as plain commands, not in `if`, `&&` or
# `||`, where `set -e` would be off inside them. The EXIT trap they set is the
# script's (bash has one EXIT trap a shell, wherever it is set): a caller
# must not set its own after grasp_cache_open.

# Set by the caller (above); named here so that shellcheck of this file alone
# knows it.
: "${grasp_script:?set grasp_script before sourcing deploy/cache.sh}"

# grasp_cache_open KIND ID: the cache folder KIND-ID. If it is complete,
# prints it and exits 0. Otherwise takes its lock, looks again, removes
# debris and makes the temporary folder. Sets (globals, used by the trap and
# by grasp_cache_close):
#   grasp_cache_dest     the folder, $cache_root/KIND-ID
#   grasp_cache_marker   its marker's name, .grasp-KIND-complete
#   grasp_cache_work     the temporary folder, removed when the script exits
grasp_cache_open() {
  local kind="$1" id="$2"
  local cache_root="${XDG_CACHE_HOME:-$HOME/.cache}/grasp"
  local name="$kind-$id"
  grasp_cache_dest="$cache_root/$name"
  grasp_cache_marker=".grasp-$kind-complete"

  if [ -e "$grasp_cache_dest/$grasp_cache_marker" ]; then
    printf '%s\n' "$grasp_cache_dest"
    exit 0
  fi

  mkdir -p "$cache_root"
  exec 9>"$cache_root/.$name.lock"
  flock 9
  # Another run may have finished while this one waited for the lock.
  if [ -e "$grasp_cache_dest/$grasp_cache_marker" ]; then
    printf '%s\n' "$grasp_cache_dest"
    exit 0
  fi

  # Under the lock no other run is installing: temporary folders left by runs
  # that were killed outright (no EXIT trap) are debris.
  rm -rf "$cache_root/.$name.tmp."*
  grasp_cache_work="$(mktemp -d "$cache_root/.$name.tmp.XXXXXX")"
  # A global, not a local: the trap runs when the script exits, after this
  # function has returned.
  trap 'rm -rf "$grasp_cache_work"' EXIT
}

# grasp_cache_close FOLDER LABEL: marks FOLDER (inside grasp_cache_work)
# complete, renames it to grasp_cache_dest, says "LABEL ready in ..." on
# stderr and prints the folder on stdout.
grasp_cache_close() {
  local folder="$1" label="$2"
  touch "$folder/$grasp_cache_marker"
  # An incomplete folder left by an older interrupted run (no marker) is replaced.
  rm -rf "$grasp_cache_dest"
  mv -T "$folder" "$grasp_cache_dest"
  echo "$grasp_script: $label ready in $grasp_cache_dest" >&2
  printf '%s\n' "$grasp_cache_dest"
}

# numpy, which every pinned Python folder here needs and grasp_pip_cache
# adds to each (one pin for all): the x86-64 Linux wheels for CPython 3.11
# to 3.14, in requirements-file form.
grasp_numpy_requirement='numpy==2.4.6 \
  --hash=sha256:89cd468399cfd2504718f0ba50e410dca55a170b61a02ad92bb18c8a65186e93 \
  --hash=sha256:90f9849678c75fe7afa2d348ac842c168b0a4d3d61919687216dfc547976d853 \
  --hash=sha256:a7830bab239b79cda9c08c2da014761cafb48da6150e1da17ac06283f43b6089 \
  --hash=sha256:a2c306dea656c12c68f51f4cea133cbe78ca7435eb28c735eac1d3ebe73be6e8'

# grasp_pip_cache KIND VERSION LABEL SIZE NEEDED_FOR WHEELS CHECK
#   <REQUIREMENTS: installs pinned wheels for this python3 with pip into the
# cache folder KIND-VERSION-cpXY (XY: the python3 on PATH, which must be
# CPython 3.11 to 3.14) and prints it; exits 0 (printed) or 1 (a message).
#   KIND, VERSION  the folder's name, e.g. tensorboard 2.22.0
#   LABEL          what it is, in messages: "installing LABEL (about SIZE)",
#                  "LABEL ready in ...", e.g. "TensorBoard 2.22.0's event reader"
#   SIZE           the download, e.g. "40 MB"
#   NEEDED_FOR     "python3 ... with pip is needed for NEEDED_FOR"
#   WHEELS         "the pinned WHEELS wheels are for CPython 3.11 to 3.14"
#   CHECK          Python run with `python3 -S` and nothing but the folder on
#                  PYTHONPATH; it must succeed before the folder is complete
#   REQUIREMENTS   stdin: the requirements file, every package pinned by
#                  version and sha256 (pip --no-deps --require-hashes
#                  --only-binary=:all: --target); numpy is added
#                  ($grasp_numpy_requirement)
grasp_pip_cache() {
  local kind="$1" version="$2" label="$3" size="$4" needed_for="$5" wheels="$6" check="$7"
  local python tag
  python="$(command -v python3 || true)"
  if [ -z "$python" ]; then
    echo "$grasp_script: python3 (3.11 to 3.14) with pip is needed for $needed_for; install python3 and python3-pip" >&2
    exit 1
  fi
  # Assigned apart from `local`, so that a python3 that fails stops the script.
  tag="$("$python" -S -c 'import sys; print(f"cp{sys.version_info[0]}{sys.version_info[1]}")')"
  case "$tag" in
    cp311 | cp312 | cp313 | cp314) ;;
    *)
      echo "$grasp_script: python3 is $tag; the pinned $wheels wheels are for CPython 3.11 to 3.14" >&2
      exit 1
      ;;
  esac

  grasp_cache_open "$kind" "$version-$tag"
  local work="$grasp_cache_work"

  if ! "$python" -m pip --version >/dev/null 2>&1; then
    echo "$grasp_script: $python has no pip; install python3-pip" >&2
    exit 1
  fi

  { cat; printf '%s\n' "$grasp_numpy_requirement"; } >"$work/requirements.txt"

  echo "$grasp_script: installing $label (about $size) into $work" >&2
  PIP_ROOT_USER_ACTION=ignore "$python" -m pip install --quiet --disable-pip-version-check --no-deps --require-hashes --only-binary=:all: \
    --target "$work/site" -r "$work/requirements.txt" >&2

  # The packages must import with nothing but this folder on the path.
  PYTHONPATH="$work/site" "$python" -S -c "$check" >&2

  grasp_cache_close "$work/site" "$label"
}
