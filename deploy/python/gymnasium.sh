#!/usr/bin/env bash
# Provides Gymnasium and what it imports, for grasp_env (deploy/python.sh)
# and its tests (python/tests/, run by tests/tests/python_env.rs), and
# prints its folder on stdout, nothing else; progress goes to stderr. Use it
# on PYTHONPATH with `python3 -S` (no site-packages: only these pinned
# packages are seen).
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/gymnasium-1.4.0-cpXY; a complete
#   folder is reused without any download.
# - The first run installs gymnasium and its four dependencies (numpy,
#   cloudpickle, typing_extensions, farama-notifications), each pinned by
#   version and sha256, with pip --require-hashes --no-deps into that folder
#   (deploy/cache.sh's grasp_pip_cache).
# - Safe to interrupt and to run concurrently (deploy/cache.sh).
set -euo pipefail

grasp_script=gymnasium.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/../cache.sh"

grasp_pip_cache gymnasium 1.4.0 "Gymnasium 1.4.0" "2 MB" "grasp_env's Gymnasium classes" "Gymnasium" \
  'import gymnasium, gymnasium.utils.env_checker, gymnasium.vector' <<'REQ'
gymnasium==1.4.0 \
  --hash=sha256:1cb947c59e7c72d8eabb2c2274c00cd20948e69f8452a9ef4092223be24fdf0e
cloudpickle==3.1.3 \
  --hash=sha256:1654f4f18e416447210a63c5c25a135d65a292156aa5fa519dfa4baf7726dddb
typing_extensions==4.16.0 \
  --hash=sha256:481caa481374e813c1b176ada14e97f1f67a4539ce9cfeb3f350d78d6370c2e8
farama-notifications==0.0.6 \
  --hash=sha256:f84839188efa1ce5bb361c2a84881b2dc2c0d0d7fb661ff00421820170930935
REQ
