#!/bin/bash
# The polar Minitaur (models/minitaur_polar.xml) against the five-bar on one card, in one call:
#   1. bench_sweep.py for each robot: the refined study end to end from a cold start (e2e), the
#      full gait rollout (gaitjax) and the bare MJX scan at
#      $BATCHES, and the C engine (mujoco.rollout, $NTHREAD threads) replaying the same recorded
#      actuator inputs;
#   2. the refined study with replicates on the polar model (sweeps/minitaur_polar_refined_replicates.toml),
#      end to end, and `gaitjax compare` against the five-bar's file $REFINED (carried; the
#      same spec with robot = "minitaur", e.g. PHASE=core's refined.h5), the table of each.
# usage (repo root, carry [".whl", ".gpuin"]): OUT=out REFINED=.gpuin/refined.h5 bash benchmarks/run_gpu_polar.sh
# env: BATCHES (default 8192,32768,65536), DURATION (1.0 s), REPS (1), NTHREAD (16), BUDGET (560 s),
#      SITE (/tmp/site), ROBOTS ("minitaur minitaur_polar"), STUDY=1 (step 2), E2E_SPEC (the e2e
#      spec, default sweeps/minitaur_refined.toml, its robot replaced).
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:-/tmp/polar_out}; SITE=${SITE:-/tmp/site}; BUDGET=${BUDGET:-560}; T0=$(date +%s)
mkdir -p "$OUT"; W=${W:-/tmp/polar_work}; mkdir -p "$W"
LOG=$OUT/polar.log
. benchmarks/gpu_env.sh
git rev-parse HEAD 2>/dev/null | tee -a "$LOG"
left() { echo $((BUDGET - $(date +%s) + T0)); }
pack() { tar czf "$OUT/extras.tgz" -C "$W" . 2>/dev/null; }
ROBOTS=${ROBOTS:-minitaur minitaur_polar}; todo=$(echo $ROBOTS | wc -w)
for robot in $ROBOTS; do
  # each robot gets its share of what is left (the last one all of it), the study's time kept back
  share=$(( ($(left) - ${STUDY_S:-200}) / todo )); todo=$((todo - 1))
  [ "$share" -lt 40 ] && { echo "== skipped bench $robot: $(left) s left" | tee -a "$LOG"; continue; }
  # the refined study (2 x 64 x 64, 5 s, one draw a cell) end to end on this robot, cold
  sed -e "s/^robot = .*/robot = \"$robot\"/" "${E2E_SPEC:-sweeps/minitaur_refined.toml}" > "$W/refined_$robot.toml"
  t python3 benchmarks/bench_sweep.py --robot "$robot" --kinds e2e,cengine,gaitjax,bare \
    --e2e-spec "$W/refined_$robot.toml" --out-dir "$W" \
    --batches "${BATCHES:-8192,32768,65536}" --duration "${DURATION:-1.0}" --reps "${REPS:-1}" \
    --nthread "${NTHREAD:-16}" --budget "$share" --out "$OUT/bench_$robot.json"
  t python3 benchmarks/bench_sweep.py --table "$OUT/bench_$robot.json"
done
if [ "${STUDY:-1}" = 1 ] && [ "$(left)" -gt 90 ]; then
  t timeout $(($(left) - 30)) $G sweep sweeps/minitaur_polar_refined_replicates.toml -o "$OUT/polar_refined.h5" -q
  t python3 -m gaitjax.studies.minitaur table --refined "$OUT/polar_refined.h5" --json "$W/table_polar.json"
  t $G plot "$OUT/polar_refined.h5" --stat mean -o "$W/polar_refined_mean.png"
  if [ -n "${REFINED:-}" ] && [ -f "$REFINED" ]; then
    t $G compare "$REFINED" "$OUT/polar_refined.h5" -o "$W/polar_vs_fivebar.png"
    t $G regions "$OUT/polar_refined.h5" --min-size 2
  fi
  pack
fi
