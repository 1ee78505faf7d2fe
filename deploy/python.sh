#!/usr/bin/env bash
# Builds grasp_env, grasp's task as a Gymnasium environment (python/), into a
# wheel in the per-user cache, and makes it usable:
#
#   deploy/python.sh                 prints a PYTHONPATH (for `python3 -S`):
#                                    the wheel installed alone, then the
#                                    pinned Gymnasium folder
#   deploy/python.sh --pip-install   installs the wheel, with its dependencies
#                                    from PyPI, into the python3 on PATH (your
#                                    virtualenv): `import grasp_env` then works
#   --profile dev|release            the Cargo profile (default release)
#   --unpacked                       no wheel: the extension module from the
#                                    workspace's own `cargo build --workspace
#                                    --bins --lib` (the build the tests share:
#                                    maturin builds one crate, so its features
#                                    differ and every dependency would be
#                                    compiled twice), beside the package's
#                                    Python files, as `maturin develop` lays
#                                    them out; prints the PYTHONPATH (the
#                                    test command uses it, --profile dev)
#
# stdout carries only the PYTHONPATH (or, with --pip-install, the wheel's
# path); progress goes to stderr. The wheel is
# ${XDG_CACHE_HOME:-$HOME/.cache}/grasp/grasp-env/PROFILE/grasp_env-*.whl
# (one CPython 3.11+ stable-ABI wheel; it links no libtorch). maturin and
# Gymnasium come pinned from deploy/python/*.sh. Cargo rebuilds only what
# changed; the wheel and its installed copy are replaced each run, under a
# lock, so concurrent runs do not see half a folder.
set -euo pipefail
cd "$(dirname "$0")/.."

profile=release
pip_install=false
unpacked=false
while [ $# -gt 0 ]; do
  case "$1" in
    --profile)
      profile="${2:-}"
      shift 2 || { echo "python.sh: --profile needs dev or release" >&2; exit 2; }
      ;;
    --pip-install)
      pip_install=true
      shift
      ;;
    --unpacked)
      unpacked=true
      shift
      ;;
    *)
      echo "python.sh: unknown argument '$1' (expected --profile dev|release, --pip-install, --unpacked)" >&2
      exit 2
      ;;
  esac
done
case "$profile" in
  dev | release) ;;
  *)
    echo "python.sh: --profile $profile: expected dev or release" >&2
    exit 2
    ;;
esac

if "$unpacked" && "$pip_install"; then
  echo "python.sh: --unpacked builds no wheel for --pip-install: give one of the two" >&2
  exit 2
fi

gymnasium="$(deploy/python/gymnasium.sh)"
cache="${XDG_CACHE_HOME:-$HOME/.cache}/grasp/grasp-env/$profile"
mkdir -p "$cache"
exec 9>"$cache/.lock"
flock 9

# (.cargo/config.toml's [env] sets PYO3_BUILD_EXTENSION_MODULE, as maturin
# does, for every cargo build here: the extension links no libpython.)
if "$unpacked"; then
  # shellcheck source=deploy/env.sh
  source deploy/env.sh
  echo "python.sh: building grasp_env's extension with the workspace ($profile profile)" >&2
  cargo build --workspace --bins --lib --locked --profile "$profile" >&2
  target="$(cargo metadata --format-version 1 --no-deps --locked | python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])')"
  case "$profile" in dev) out_dir=debug ;; *) out_dir="$profile" ;; esac
  rm -rf "$cache/unpacked.tmp"
  mkdir -p "$cache/unpacked.tmp/grasp_env"
  cp python/grasp_env/*.py "$cache/unpacked.tmp/grasp_env/"
  # The module name maturin gives it (pyproject.toml's module-name), with the stable ABI's suffix.
  cp "$target/$out_dir/lib_core.so" "$cache/unpacked.tmp/grasp_env/_core.abi3.so"
  PYTHONPATH="$cache/unpacked.tmp:$gymnasium" python3 -S -c 'import grasp_env' >&2
  rm -rf "$cache/unpacked"
  mv -T "$cache/unpacked.tmp" "$cache/unpacked"
  echo "python.sh: grasp_env ready, unpacked: $cache/unpacked" >&2
  printf '%s\n' "$cache/unpacked:$gymnasium"
  exit 0
fi

maturin="$(deploy/python/maturin.sh)/bin/maturin"

echo "python.sh: building grasp_env's wheel ($profile profile)" >&2
rm -rf "$cache/wheel.tmp"
# --compatibility linux: a wheel for this machine's glibc; stdout is the
# caller's, so maturin's own output goes to stderr.
"$maturin" build --quiet --locked --profile "$profile" --manifest-path python/Cargo.toml \
  --compatibility linux --out "$cache/wheel.tmp" >&2
wheel="$(ls "$cache"/wheel.tmp/grasp_env-*.whl)"
rm -f "$cache"/grasp_env-*.whl
mv "$wheel" "$cache/"
wheel="$cache/$(basename "$wheel")"
rmdir "$cache/wheel.tmp"

if "$pip_install"; then
  echo "python.sh: pip install $wheel into $(command -v python3)" >&2
  python3 -m pip install --quiet --force-reinstall "$wheel" >&2
  printf '%s\n' "$wheel"
  exit 0
fi

rm -rf "$cache/site.tmp"
PIP_ROOT_USER_ACTION=ignore python3 -m pip install --quiet --disable-pip-version-check --no-deps \
  --target "$cache/site.tmp" "$wheel" >&2
PYTHONPATH="$cache/site.tmp:$gymnasium" python3 -S -c 'import grasp_env' >&2
rm -rf "$cache/site"
mv -T "$cache/site.tmp" "$cache/site"
echo "python.sh: grasp_env ready: $wheel" >&2
printf '%s\n' "$cache/site:$gymnasium"
