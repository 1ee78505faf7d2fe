#!/usr/bin/env bash
# The README's test command: sets up what the tests need on first use
# (CPU libtorch in a per-user cache, the workspace's binaries), then runs
# every test of the workspace. Later runs reuse what is already there.
set -euo pipefail
cd "$(dirname "$0")/.."

# shellcheck source=deploy/env.sh
source deploy/env.sh

echo "test.sh: building the binaries the end-to-end tests start" >&2
cargo build --workspace --bins --locked
cargo test --workspace --locked "$@"
