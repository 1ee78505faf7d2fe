#!/usr/bin/env bash
# Provides TensorBoard's own Python event reader, for the test that reads the
# learner's event files back (learner/tests/tensorboard.rs), and prints its
# folder on stdout, nothing else; progress goes to stderr. Use it as
# PYTHONPATH with `python3 -S` (no site-packages, so only these pinned
# packages are seen). To look at runs, install the whole TensorBoard
# (`pip install tensorboard`): this folder lacks the web server's packages.
#
# - The folder is a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/tensorboard-2.22.0-cpXY (XY: the
#   python3 running this, since numpy is built per Python version). A
#   complete folder is reused without any download.
# - The first run installs, with pip --require-hashes --no-deps into that
#   folder (--target), exactly what
#   tensorboard.backend.event_processing.event_accumulator imports:
#   tensorboard, protobuf (its messages), numpy (tensorboard.data_compat and
#   tensor_util) and absl-py (the tensorflow stub's flags), each pinned by
#   version and sha256; numpy's wheels for CPython 3.11 to 3.14 are all
#   listed and pip takes the one for this Python. The server's own
#   dependencies (werkzeug, grpcio, markdown, tensorboard-data-server, ...)
#   are not installed: the event reader does not need them.
# - Safe to interrupt and to run concurrently: the work happens in a
#   temporary folder next to the cache under a lock, and only a complete
#   folder is renamed into place (deploy/cache.sh).
set -euo pipefail

grasp_script=tensorboard.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/cache.sh"

version="2.22.0"
# The reader must import with nothing but the folder on the path.
grasp_pip_cache tensorboard "$version" "TensorBoard $version's event reader" "40 MB" \
  "TensorBoard's event reader" "numpy" \
  'from tensorboard.backend.event_processing import event_accumulator' <<'EOF'
tensorboard==2.22.0 --hash=sha256:ae3fd7746625789a96376b9b64118d2746f5fefe608d09b87f1f0df9a0886f34
protobuf==7.37.0 --hash=sha256:b711b8fea9ed92527a2239b1fc22b6f70a05ef1d58ff602d4698e35f10b271c7
absl-py==2.5.1 --hash=sha256:721200f2f0e9960f2ca9dc3a2a706b201f5f75d812c158f059cbbe29eeafbdb8
EOF
