#!/bin/bash
# Where the time of a Minitaur rollout goes: the gaitjax rollout and the bare MJX scan (open-loop
# replay of a recorded trot) at the model's own constraint-solver settings (Newton, 4 iterations,
# 6 line-search iterations) and with fewer iterations, one bench_sweep.py process per setting,
# then the refined study end to end on the same card.
#
# usage (repo root, carry [".whl"]):  OUT=/tmp/solver bash benchmarks/run_gpu_solver.sh
# env (defaults): OUT=/tmp/bench_solver, BATCHES=32768, DURATION=1.0, REPS=1, SETTINGS="4:6 2:4 1:2"
#   (iterations:ls_iterations), E2E=1 (also the e2e refined study), SITE=/tmp/site.
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:-/tmp/bench_solver}
mkdir -p "$OUT"
SITE=${SITE:-/tmp/site}
BATCHES=${BATCHES:-32768}
DURATION=${DURATION:-1.0}
REPS=${REPS:-1}
SETTINGS=${SETTINGS:-"4:6 2:4 1:2"}
E2E=${E2E:-1}
export PYTHONUNBUFFERED=1 TF_CPP_MIN_LOG_LEVEL=2
if ls .whl/*.whl >/dev/null 2>&1; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$SITE" .whl/*.whl \
    2>&1 | grep -v "Running pip as the 'root' user"
  export PYTHONPATH=$SITE:$PWD
else
  export PYTHONPATH=$PWD
fi
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader 2>&1
for s in $SETTINGS; do
  it=${s%%:*}; ls=${s##*:}
  echo "== solver iterations $it, line-search iterations $ls"
  python3 benchmarks/bench_sweep.py --kinds gaitjax,bare --batches "$BATCHES" --duration "$DURATION" \
    --reps "$REPS" --solver-iterations "$it" --ls-iterations "$ls" --out "$OUT/solver_${it}_${ls}.json" \
    2>&1 | grep -v -i -e "failed to import warp" -e '^{' -e '^# {'
done
if [ "$E2E" = 1 ]; then
  echo "== e2e refined study"
  python3 benchmarks/bench_sweep.py --kinds e2e --e2e-spec sweeps/minitaur_refined.toml --out "$OUT/e2e.json" \
    --out-dir "$OUT" 2>&1 | grep -v -i -e "failed to import warp" -e '^{' -e '^# {'
fi
ls -la "$OUT"
