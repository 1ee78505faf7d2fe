#!/usr/bin/env bash
# Provides CPU libtorch 2.13.0 (the version tch 0.26 / torch-sys 0.26 expect)
# and prints its folder on stdout, nothing else; progress goes to stderr.
#
# - A LIBTORCH already set by the user is respected: it is printed as is.
# - Otherwise libtorch lives in a per-user cache outside the repository,
#   ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/libtorch-2.13.0-cpu, so every clone
#   on the machine shares it. A complete cache is reused without any download.
# - The first run assembles a slim CPU-only libtorch from three PyPI wheels,
#   each pinned by version and sha256 (pip --require-hashes):
#     include/  = the torch wheel's torch/include
#     lib/      = libtorch_cpu.so, libc10.so, libgomp.so.1 (torch wheel),
#                 libcudart.so.13 and libcupti.so.13 (which libtorch_cpu.so
#                 names as NEEDED), and libtorch.so -> libtorch_cpu.so.
#   libtorch_cuda*.so is left out on purpose: torch-sys links the CUDA stack
#   only when lib/libtorch_cuda.so exists, so the build is CPU-only.
# - Safe to interrupt and to run concurrently: the work happens in a temporary
#   folder next to the cache under a lock, and only a complete folder is
#   renamed into place (deploy/cache.sh).
set -euo pipefail

grasp_script=libtorch.sh
# shellcheck source=deploy/cache.sh
source "$(dirname "${BASH_SOURCE[0]}")/cache.sh"

if [ -n "${LIBTORCH:-}" ]; then
  if [ ! -e "$LIBTORCH/lib/libtorch_cpu.so" ]; then
    echo "libtorch.sh: warning: LIBTORCH=$LIBTORCH has no lib/libtorch_cpu.so; using it anyway because you set it" >&2
  fi
  printf '%s\n' "$LIBTORCH"
  exit 0
fi

version="2.13.0"
grasp_cache_open libtorch "$version-cpu"
work="$grasp_cache_work"

# The wheels, by exact file: the torch wheel is the CPython 3.11 one (its
# headers and libraries are the same for every Python version; the tag only
# makes the pinned hash well defined), whatever Python runs pip.
cat >"$work/requirements.txt" <<'EOF'
torch==2.13.0 --hash=sha256:60fcdcb2f3876e21146cb4524ef06397d727ca9ad5f020818547e25075fe3cb7
nvidia-cuda-runtime==13.0.96 --hash=sha256:7f82250d7782aa23b6cfe765ecc7db554bd3c2870c43f3d1821f1d18aebf0548
nvidia-cuda-cupti==13.0.85 --hash=sha256:4eb01c08e859bf924d222250d2e8f8b8ff6d3db4721288cf35d14252a4d933c8
EOF

python="$(command -v python3 || true)"
if [ -z "$python" ] || ! "$python" -m pip --version >/dev/null 2>&1; then
  echo "libtorch.sh: python3 with pip is needed to fetch the libtorch wheels; install python3-pip, or set LIBTORCH to an existing libtorch $version" >&2
  exit 1
fi

echo "libtorch.sh: downloading libtorch $version wheels (about 540 MB) into $work" >&2
"$python" -m pip download --quiet --no-deps --require-hashes --only-binary=:all: \
  --python-version 3.11 --implementation cp --abi cp311 \
  --platform manylinux_2_28_x86_64 --platform manylinux_2_25_x86_64 \
  --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 \
  --dest "$work/wheels" -r "$work/requirements.txt" >&2

echo "libtorch.sh: assembling CPU-only libtorch" >&2
"$python" - "$work/wheels" "$work/libtorch" <<'EOF'
import glob, os, shutil, sys, zipfile

wheels, out = sys.argv[1], sys.argv[2]
lib = os.path.join(out, "lib")
os.makedirs(lib)

def one(pattern):
    found = glob.glob(os.path.join(wheels, pattern))
    if len(found) != 1:
        sys.exit(f"libtorch.sh: expected one wheel matching {pattern} in {wheels}, found {found}")
    return found[0]

def copy_member(z, name, target):
    with z.open(name) as src, open(target, "wb") as dst:
        shutil.copyfileobj(src, dst, 1 << 20)
    os.chmod(target, 0o755 if name.endswith((".so", ".so.1", ".so.13")) else 0o644)

with zipfile.ZipFile(one("torch-*.whl")) as z:
    for name in z.namelist():
        if name.startswith("torch/include/") and not name.endswith("/"):
            target = os.path.join(out, name[len("torch/"):])
            os.makedirs(os.path.dirname(target), exist_ok=True)
            copy_member(z, name, target)
    for so in ("libtorch_cpu.so", "libc10.so", "libgomp.so.1"):
        copy_member(z, "torch/lib/" + so, os.path.join(lib, so))
with zipfile.ZipFile(one("nvidia_cuda_runtime-*.whl")) as z:
    copy_member(z, "nvidia/cu13/lib/libcudart.so.13", os.path.join(lib, "libcudart.so.13"))
with zipfile.ZipFile(one("nvidia_cuda_cupti-*.whl")) as z:
    copy_member(z, "nvidia/cu13/lib/libcupti.so.13", os.path.join(lib, "libcupti.so.13"))
os.symlink("libtorch_cpu.so", os.path.join(lib, "libtorch.so"))
EOF

grasp_cache_close "$work/libtorch" "libtorch $version"
