#!/usr/bin/env bash
# The README's test command: sets up what the tests need on first use
# (CPU libtorch, TensorBoard's event reader, ONNX Runtime, maturin and
# Gymnasium in a per-user cache; grasp_env's wheel; the workspace's
# binaries), then runs every test of the workspace. Later runs reuse what is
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

# grasp_env, the Python package (tests/tests/python_env.rs), in the dev profile: it reuses the tests' build.
GRASP_PYTHON_ENV="$(deploy/python.sh --profile dev)"
export GRASP_PYTHON_ENV

echo "test.sh: building the binaries the end-to-end tests start" >&2
cargo build --workspace --bins --locked
cargo test --workspace --locked "$@"
