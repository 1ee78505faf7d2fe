#!/usr/bin/env bash
# The README's test command: sets up what the tests need on first use
# (CPU libtorch, TensorBoard's event reader, ONNX Runtime, Gymnasium and
# Stable-Baselines3 with PyTorch in a per-user cache; the workspace's
# binaries and grasp_env's extension module), then runs every test of the
# workspace. Later runs reuse what is
# already there.
set -euo pipefail
cd "$(dirname "$0")/.."

# shellcheck source=deploy/env.sh
source deploy/env.sh

# TensorBoard's own event reader, pinned (learner/tests/tensorboard.rs reads the event files with it).
GRASP_TENSORBOARD_READER="$(deploy/tensorboard.sh)"
export GRASP_TENSORBOARD_READER
# ONNX Runtime, pinned (learner/tests/onnx_export.rs runs exported policies with it).
GRASP_ONNXRUNTIME="$(deploy/peer/onnxruntime.sh)"
export GRASP_ONNXRUNTIME

# Stable-Baselines3 and PyTorch, pinned (deploy/bench.sh's peer lines, run in
# short mode by tests/tests/bench_lines.rs): about 2.4 GB the first time, so
# fetched while the build below runs, and waited for before the tests.
sb3_log="$(mktemp)"
deploy/peer/sb3.sh >/dev/null 2>"$sb3_log" &
sb3_pid=$!

echo "test.sh: building the binaries the end-to-end tests start and grasp_env's extension module" >&2
cargo build --workspace --bins --lib --locked
if ! wait "$sb3_pid"; then
  cat "$sb3_log" >&2
  echo "test.sh: deploy/peer/sb3.sh could not install Stable-Baselines3 (above: why)" >&2
  exit 1
fi
cat "$sb3_log" >&2
rm -f "$sb3_log"
# grasp_env, the Python package (tests/tests/python_env.rs): the extension
# module of the build above beside the package's Python files, no wheel
# (maturin's build of one crate would compile every dependency again).
GRASP_PYTHON_ENV="$(deploy/python.sh --profile dev --unpacked)"
export GRASP_PYTHON_ENV

cargo test --workspace --locked "$@"
