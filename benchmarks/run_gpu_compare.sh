#!/bin/bash
# One GPU call: the gaitjax rollout and the bare MJX scan of this tree against those of an earlier
# tree, in the same call on the same card (the baseline measured beside the change).
#
# usage (repo root, carry [".whl", ".old"]):
#   git archive <commit> gaitjax benchmarks models sweeps pyproject.toml | tar -x -C .old   # here, once
#   OLD=.old bash benchmarks/run_gpu_compare.sh
# env (defaults): OLD=.old, OUT=/tmp/bench_out, BATCHES=16384,32768, DURATION=2.0, REPS=3,
#   BUDGET=500 s for both, SITE=/tmp/site. Files in $OUT: new.json, old.json, compare.log.
set -u
cd "$(dirname "$0")/.." || exit 1
OLD=${OLD:-.old}
OUT=${OUT:-/tmp/bench_out}
BATCHES=${BATCHES:-16384,32768}
DURATION=${DURATION:-2.0}
REPS=${REPS:-3}
BUDGET=${BUDGET:-500}
SITE=${SITE:-/tmp/site}
mkdir -p "$OUT"
export PYTHONUNBUFFERED=1 TF_CPP_MIN_LOG_LEVEL=2 GAITJAX_CACHE=off
LOG=$OUT/compare.log
T0=$(date +%s)
filt() { grep -v --line-buffered -i -e "failed to import warp" -e "mujoco_warp" -e "warp-lang"; true; }
if ls .whl/*.whl >/dev/null 2>&1; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$SITE" \
    .whl/*.whl 2>&1 | grep -v "Running pip as the 'root' user" | tee -a "$LOG"
fi
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 | tee -a "$LOG"
PYTHONPATH=$SITE python3 -c "import jax, jaxlib, mujoco, numpy; print('jax', jax.__version__, 'jaxlib', jaxlib.__version__, 'mujoco', mujoco.__version__, 'numpy', numpy.__version__, jax.devices())" 2>&1 | filt | tee -a "$LOG"
half=$((BUDGET / 2))
for which in new old; do
  dir=$PWD; [ "$which" = old ] && dir=$PWD/$OLD
  echo "== $which tree ($dir), $(( $(date +%s) - T0 )) s" | tee -a "$LOG"
  (cd "$dir" && PYTHONPATH=$SITE:$dir timeout -k 5 $half python3 benchmarks/bench_sweep.py --kinds gaitjax,bare \
     --batches "$BATCHES" --duration "$DURATION" --reps "$REPS" --budget $((half - 20)) \
     --out "$OUT/$which.json") 2>&1 | filt | tee -a "$LOG"
done
echo "== done in $(( $(date +%s) - T0 )) s" | tee -a "$LOG"
