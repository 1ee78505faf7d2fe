#!/usr/bin/env bash
# Provides maturin, the build tool of grasp_env's wheel (deploy/python.sh),
# and prints its folder on stdout, nothing else (the tool is FOLDER/bin/maturin,
# a binary); progress goes to stderr.
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/maturin-1.16.0-cpXY; a complete
#   folder is reused without any download.
# - The first run installs PyPI's maturin wheel (x86-64 Linux, a static
#   binary), pinned by version and sha256, with pip --require-hashes
#   --no-deps into that folder (deploy/cache.sh's grasp_pip_cache; it adds
#   numpy, unused here).
# - Safe to interrupt and to run concurrently (deploy/cache.sh).
set -euo pipefail

grasp_script=maturin.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/../cache.sh"

grasp_pip_cache maturin 1.16.0 "maturin 1.16.0" "11 MB" "grasp_env's wheel" "maturin" \
  'import os; p = os.path.join(os.environ["PYTHONPATH"], "bin", "maturin"); assert os.access(p, os.X_OK), p' <<'REQ'
maturin==1.16.0 \
  --hash=sha256:837db2f4d93d4899c3ac393fb3cc9eebf35b6002336e5d574f4a4fb6c49fe283
REQ
