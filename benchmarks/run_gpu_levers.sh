#!/bin/bash
# The speed issue's levers, one change at a time, on one GPU: each variant of the robot's model
# (benchmarks/model_variants.py) through bench_sweep.py in its own process (so that a variant's
# XLA flags apply), the first variant the baseline of the same call; then one table of them all.
# PHASE=fidelity runs benchmarks/variant_fidelity.py on the GPU-sized spec for FID_VARIANTS;
# PHASE=e2e the refined study end to end with the compile cache empty, then filled.
# PHASE=maps the replicated refined study (MAP_SPEC) once per MAP_VARIANTS (the first the
# baseline of the same call), each by variant_fidelity.py --one, then the seed's findings table of
# each file (gaitjax study minitaur table --refined, JSON beside it).
#
# usage (repo root, carry [".whl"]):  PHASE=speed OUT=out bash benchmarks/run_gpu_levers.sh
# env (defaults): PHASE=speed (speed, fidelity, e2e, or several: "speed e2e"), ROBOT=minitaur,
#   BATCHES=32768, DURATION=1.0, REPS=1, VARIANTS (one per line; the first the baseline),
#   FID_SPEC=sweeps/minitaur_fidelity_gpu.toml, FID_VARIANTS (one per line), SITE=/tmp/site,
#   MAP_SPEC=sweeps/minitaur_refined_replicates.toml, MAP_VARIANTS (one per line), MAP_SEED.
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:?set OUT to the folder whose files come back}
mkdir -p "$OUT"
SITE=${SITE:-/tmp/site}
PHASE=${PHASE:-speed}
ROBOT=${ROBOT:-minitaur}
BATCHES=${BATCHES:-32768}
DURATION=${DURATION:-1.0}
REPS=${REPS:-1}
VARIANTS=${VARIANTS:-"base
nofl:frictionloss=0
sf:smooth_friction=0.02
nofl_torso1:frictionloss=0;pair_condim=torso_*:1
lean3:frictionloss=0;pair_condim=torso_*:1;opt.ls_iterations=3
sflean3:smooth_friction=0.02;pair_condim=torso_*:1;opt.ls_iterations=3"}
FID_SPEC=${FID_SPEC:-sweeps/minitaur_fidelity_gpu.toml}
FID_VARIANTS=${FID_VARIANTS:-"sf:smooth_friction=0.02
lean3:frictionloss=0;pair_condim=torso_*:1;opt.ls_iterations=3
sflean3:smooth_friction=0.02;pair_condim=torso_*:1;opt.ls_iterations=3"}
MAP_SPEC=${MAP_SPEC:-sweeps/minitaur_refined_replicates.toml}
MAP_VARIANTS=${MAP_VARIANTS:-"base
tq50:torque_limit=5.0"}
MAP_SEED=${MAP_SEED:-}
LOG=${LOG:-$OUT/levers.log}
. benchmarks/gpu_env.sh

for phase in $PHASE; do
  case "$phase" in
  speed)
    files=()
    i=0
    while IFS= read -r v; do
      [ -z "$v" ] && continue
      name=${v%%:*}
      kinds=gaitjax
      [ $i = 0 ] && kinds=gaitjax,bare  # the baseline also against the bare physics scan
      echo "== $ROBOT, variant $v"
      python3 benchmarks/bench_sweep.py --robot "$ROBOT" --kinds "$kinds" --batches "$BATCHES" \
        --duration "$DURATION" --reps "$REPS" --variant "$v" --out "$OUT/lever_${ROBOT}_${name}.json" 2>&1 \
        | quiet | grep -e '^| gaitjax' -e '^| bare' -e 'rror'
      files+=("$OUT/lever_${ROBOT}_${name}.json")
      i=$((i + 1))
    done <<< "$VARIANTS"
    python3 benchmarks/bench_sweep.py --levers "${files[@]}" | tee "$OUT/levers_${ROBOT}.md"
    ;;
  fidelity)
    args=()
    while IFS= read -r v; do [ -n "$v" ] && args+=(--variant "$v"); done <<< "$FID_VARIANTS"
    python3 benchmarks/variant_fidelity.py "$FID_SPEC" --out "$OUT/fidelity" "${args[@]}" 2>&1 | quiet \
      | grep -v -e '^gaitjax: file' -e 'estimated time' | tee "$OUT/fidelity.log" | tail -20
    ;;
  e2e)
    # the cache off first (the baseline of the same call), then an empty cache, then the same filled
    python3 benchmarks/bench_sweep.py --kinds e2e,e2e-cache --e2e-spec sweeps/minitaur_refined.toml \
      --out "$OUT/e2e_cache.json" --out-dir "$OUT/e2e" 2>&1 | quiet | tail -6
    ;;
  maps)
    mkdir -p "$OUT/maps"
    while IFS= read -r v; do
      [ -z "$v" ] && continue
      name=${v%%:*}
      echo "== map $MAP_SPEC, variant $v${MAP_SEED:+, seed $MAP_SEED}" | tee -a "$LOG"
      t python3 benchmarks/variant_fidelity.py "$MAP_SPEC" --one "$v" -o "$OUT/maps/$name.h5" \
        ${MAP_SEED:+--seed $MAP_SEED} | quiet | grep -v -e '^gaitjax: file' -e 'estimated time'
      [ -f "$OUT/maps/$name.h5" ] && $G study minitaur table --refined "$OUT/maps/$name.h5" \
        --json "$OUT/maps/$name.table.json" 2>&1 | quiet | tee "$OUT/maps/$name.table.md"
    done <<< "$MAP_VARIANTS"
    ;;
  *) echo "unknown PHASE $phase"; exit 2 ;;
  esac
done
ls -la "$OUT"
