#!/usr/bin/env bash
# Whether outcomes hang on the solver's convergence: the same study episodes
# (actor eval --seed 7, which no training or evaluation uses) with
# physics.solver_iterations replaced, for the scripted controller and the
# committed policies (fast, robust),
# beside physics_step_us at each count.
# Prints one JSON line per (policy, solver iterations) on stdout: the
# config, the policy, the solver iterations, physics_step_us at that count
# (`actor bench --value-of`) and, as "eval", `actor eval`'s own JSON result
# (episodes, success_rate, mean_length, ends, ...).
#
#   deploy/solver_check.sh [ITERATIONS...]      (default: 1 2 4 8 16)
#
# Episodes per line: GRASP_SOLVER_CHECK_EPISODES (default 200).
set -euo pipefail
cd "$(dirname "$0")/.."
source deploy/env.sh

counts=("$@")
[ "${#counts[@]}" -gt 0 ] || counts=(1 2 4 8 16)
episodes="${GRASP_SOLVER_CHECK_EPISODES:-200}"
bin="${CARGO_TARGET_DIR:-target}/release"
cargo build --release --quiet --locked --workspace --bin actor

probes=(
  "assets/config/fast.toml scripted"
  "assets/config/fast.toml assets/policies/fast.safetensors"
  "assets/config/robust.toml assets/policies/robust.safetensors"
)
for n in "${counts[@]}"; do
  step_us="$("$bin/actor" bench --config assets/config/fast.toml --seconds 2 --solver-iterations "$n" \
    --value-of physics_step_us 2>/dev/null)"
  for probe in "${probes[@]}"; do
    read -r config policy <<<"$probe"
    result="$("$bin/actor" eval --config "$config" --policy "$policy" --episodes "$episodes" --seed 7 \
      --solver-iterations "$n" 2>/dev/null)"
    printf '{"config": "%s", "policy": "%s", "solver_iterations": %s, "physics_step_us": %s, "eval": %s}\n' \
      "$config" "$policy" "$n" "$step_us" "$result"
  done
done
