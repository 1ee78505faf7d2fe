#!/usr/bin/env bash
# Provides MuJoCo's engine and Python bindings, for deploy/peer/mujoco_step.py
# (the mujoco_physics_step_us line of deploy/bench.sh), and prints its folder
# on stdout, nothing else; progress goes to stderr. Use it as PYTHONPATH with
# `python3 -S` (no site-packages, so only these pinned packages are seen).
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/mujoco-4.0.1-cpXY (XY: the python3
#   running this, since the bindings and numpy are built per Python version).
#   A complete folder is reused without any download.
# - The first run installs, with pip --require-hashes --no-deps into that
#   folder (--target), exactly what `import mujoco` needs: mujoco-core (the
#   engine, libmujoco, and its bindings; PyPI's `mujoco` 4.0.1 is mujoco-core
#   plus the viewer: mujoco-studio, glfw, pyopengl, not needed to step) and
#   numpy, each pinned by version and sha256; the x86-64 Linux wheels for
#   CPython 3.11 to 3.14 are all listed and pip takes the one for this Python.
# - Safe to interrupt and to run concurrently: the work happens in a
#   temporary folder next to the cache under a lock, and only a complete
#   folder is renamed into place (deploy/cache.sh).
set -euo pipefail

grasp_script=mujoco.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/../cache.sh"

version="4.0.1"
# The engine must load and step with nothing but the folder on the path.
grasp_pip_cache mujoco "$version" "MuJoCo $version" "105 MB" \
  "MuJoCo" "MuJoCo and numpy" \
  'import mujoco; m = mujoco.MjModel.from_xml_string("<mujoco/>"); mujoco.mj_step(m, mujoco.MjData(m))' <<'REQ'
mujoco-core==4.0.1 \
  --hash=sha256:be28c0c7587347ef996b4de0487264e9da296282082b092bae211a9163e9aed6 \
  --hash=sha256:efbfb6e8f2bd63c5f19473f8093f01696937ef453d647b3c7a92620f5873b845 \
  --hash=sha256:578c67b41be8a715b488f1f1b6bab13534f11c020d407b9605826f72eed086b3 \
  --hash=sha256:a7f604671bc606ecd4753c32adba37587dc4022735e16c75c9f4fffd3e202bf2
REQ
