#!/usr/bin/env bash
# Provides ONNX Runtime's CPU inference and its Python bindings, for
# deploy/peer/onnx_actions.py (the test that checks `learner export-policy
# --onnx` against the actors' forward pass, tests/tests/onnx_export.rs), and
# prints its folder on stdout, nothing else; progress goes to stderr. Use it
# as PYTHONPATH with `python3 -S` (no site-packages, so only these pinned
# packages are seen).
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/onnxruntime-1.32.0-cpXY (XY: the
#   python3 running this, since the bindings and numpy are built per Python
#   version). A complete folder is reused without any download.
# - The first run installs, with pip --require-hashes --no-deps into that
#   folder (--target), exactly what an InferenceSession needs: onnxruntime
#   (PyPI's CPU build) and numpy, each pinned by version and sha256; the
#   x86-64 Linux wheels for CPython 3.11 to 3.14 are all listed and pip takes
#   the one for this Python. onnxruntime's other dependencies (coloredlogs,
#   flatbuffers, packaging, protobuf, sympy) serve its tools, not inference,
#   and are not installed.
# - Safe to interrupt and to run concurrently: the work happens in a
#   temporary folder next to the cache under a lock, and only a complete
#   folder is renamed into place (deploy/cache.sh).
set -euo pipefail

grasp_script=onnxruntime.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/../cache.sh"

version="1.32.0"
# A session must start with nothing but the folder on the path.
grasp_pip_cache onnxruntime "$version" "ONNX Runtime $version" "45 MB" \
  "ONNX Runtime" "ONNX Runtime and numpy" \
  'import onnxruntime; assert "CPUExecutionProvider" in onnxruntime.get_available_providers()' <<'REQ'
onnxruntime==1.32.0 \
  --hash=sha256:5a34fc4dfeb5a7b4a74c95dcba1e773d722abda720b474edf1b0c419dc6d163d \
  --hash=sha256:99e1074c4b2197accd5073052a465361be17b89c093b8ffb6e6bd8f986c52df8 \
  --hash=sha256:02ea12a28c069ea8510093d95a7f6ff8126bfd9fc5c0d3381c03b80fb2b424ba \
  --hash=sha256:48b878f9551d465aa79ee94ecaf49a1f6b5d27f2975efa775ded374db14d0af1
REQ
