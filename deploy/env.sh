# Sourced by every script in deploy/: the environment a grasp build needs.
# Provides CPU libtorch (deploy/libtorch.sh) and exports LIBTORCH for tch.
grasp_deploy_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ -x "$grasp_deploy_dir/libtorch.sh" ]; then
  LIBTORCH="$("$grasp_deploy_dir/libtorch.sh")"
  export LIBTORCH
fi
