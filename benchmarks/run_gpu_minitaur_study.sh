#!/bin/bash
# GPU calls for the Minitaur calibration and study (gaitjax/studies/MINITAUR.md). From the repo
# root, carry [".whl"]. PHASE=study (default):
#   1. the calibration sweep (sweeps/minitaur_calibration.toml), scored by objectives A and B;
#   2. objective A's servo values into the broad calibration (minitaur_calibration_broad.toml),
#      scored likewise;
#   3. the refined and broad studies with replicates, with the chosen values in [fixed];
#   4. gaitjax study minitaur table, plots of mean and survival, regions; with SEED1=1 (default)
#      the refined study again at seed 1 and gaitjax compare of the two.
# PHASE=core: step 1, objective A's values into the refined study and into the CMA-ES spec
#   (sweeps/minitaur_refined_cmaes_replicates.toml), the refined study at seeds 0 and 1 (seed 1
#   only while the seed-0 map's own time is left) and gaitjax compare (the replicates issue's grid), then CMA-ES on the replicate-mean cost with
#   n = $NS (default 4) while time is left, and benchmarks/cmaes_replicates_report.py against the
#   seed-0 grid.
# PHASE=broad: steps 2-4 for the broad study from an earlier calibration file $CALIB (carried),
#   and the table with $REFINED (the refined study's file, carried) if given; then CMA-ES as in
#   PHASE=core at each n of $NS2, if given, reported against $REFINED.
# PHASE=cmaes: CMA-ES with the shipped spec (its [fixed] values as calibrated) at each n of $NS,
#   max_evals = $TOTAL_EVALS / n samples a symmetry (the same rollouts a run at every n), popsize
#   $POP if given, reported against the grid file $GRID (carried) and, with REEVAL=1 (default),
#   against its panel minima re-evaluated on 32 fresh rollouts (a sweep of 256 rollouts, run first).
#   Without GRID the runs alone (report them later with PHASE=grid, or on any machine).
# PHASE=grid: the refined study with the shipped spec at seed 0, its panel minima re-evaluated on
#   32 fresh rollouts, and, with CMAES (CMA-ES files of PHASE=cmaes, carried), the report of them.
# PHASE=maps: steps 3-4 with the shipped specs (their [fixed] values as calibrated), no calibration.
# PHASE=sensitivity: each calibrated parameter of $CAL (a refined spec with the chosen values,
#   e.g. one written by PHASE=study) at x0.8 and x1.2 on the refined study at 2 x 32 x 32 x 4,
#   and the base at the same size; the table of each. Stops starting runs when $BUDGET s are spent.
#   ONLY (names of benchmarks/minitaur_sensitivity.py's list, space-separated): those alone.
# PHASE=place: the five broad maps of benchmarks/minitaur_broad_place.py (the 5 s and the 10 s
#   calibration's kd, ki, tilt, and each switched alone) at 2 x $SIZE x $SIZE x 4, the table of
#   each, then the rule's report (gaitjax/studies/MINITAUR.md, "What moves the broad minima").
# env: OUT (results), SITE=/tmp/site, SIZE (sensitivity grid), CHUNK (rollouts per chunk, e.g. 32
# on a CPU). Logs: $OUT/<phase>.log.
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:-/tmp/minitaur_out}; SITE=${SITE:-/tmp/site}; PHASE=${PHASE:-study}
BUDGET=${BUDGET:-560}; T0=$(date +%s)
mkdir -p "$OUT"; W=${W:-/tmp/minitaur_work}; mkdir -p "$W"
# what comes back: the big .h5 files and the log in $OUT, everything else packed into $OUT/extras.tgz
pack() { tar czf "$OUT/extras.tgz" --exclude="*.sens.h5" -C "$W" . 2>/dev/null; }
LOG=$OUT/$PHASE.log
. benchmarks/gpu_env.sh
git rev-parse HEAD 2>/dev/null | tee -a "$LOG"
S="python3 -m gaitjax.studies.minitaur"
left() { echo $((BUDGET - $(date +%s) + T0)); }
SERVO="--only servo.kp --only servo.kd --only servo.ki --only servo.tau"
# the specs (override to try the driver small on a CPU)
CALSPEC=${CALSPEC:-sweeps/minitaur_calibration.toml}; BCALSPEC=${BCALSPEC:-sweeps/minitaur_calibration_broad.toml}
REFSPEC=${REFSPEC:-sweeps/minitaur_refined_replicates.toml}; BROADSPEC=${BROADSPEC:-sweeps/minitaur_broad_replicates.toml}
SIZE=${SIZE:-32}
# CMA-ES on the replicate-mean cost at each n of $3..., the values of calibration file $1 in
# the CMA-ES spec, each started while at least $NEED s are left; then the report against grid $2
cmaes() {
  local cal=$1 grid=$2; shift 2
  t $S calibrate "$cal" --objective A --top 1 --apply "${CMASPEC:-sweeps/minitaur_refined_cmaes_replicates.toml}" -o "$W/cmaes.toml"
  for n in "$@"; do
    if [ "$(left)" -lt "${NEED:-90}" ]; then echo "== skipped cmaes n=$n: $(left) s left" | tee -a "$LOG"; continue; fi
    sed -e "s/^max_evals = .*/max_evals = $((${TOTAL_EVALS:-24000} / n))/" -e "s/^n = .*/n = $n/" "$W/cmaes.toml" > "$W/cmaes_n$n.toml"
    t timeout -k 5 $(($(left) - 15)) $G optimize "$W/cmaes_n$n.toml" -o "$OUT/cmaes_n$n.h5" -q
  done
  ls "$OUT"/cmaes_n*.h5 >/dev/null 2>&1 && [ -f "$grid" ] && t python3 benchmarks/cmaes_replicates_report.py "$grid" \
    "$OUT"/cmaes_n*.h5 --json "$W/cmaes_report.json"
}
if [ "$PHASE" = study ]; then
  t $G sweep "$CALSPEC" -o "$OUT/calib.h5" -q
  t $S calibrate "$OUT/calib.h5" --objective B --top 5
  t $S calibrate "$OUT/calib.h5" --objective A --top 10 --apply "$REFSPEC" -o "$W/refined.toml"
  t $S calibrate "$OUT/calib.h5" --objective A --top 1 $SERVO --apply "$BCALSPEC" -o "$W/calib_broad.toml"
  t $G sweep "$W/calib_broad.toml" -o "$OUT/calib_broad.h5" -q
  t $S calibrate "$OUT/calib_broad.h5" --objective B --top 5
  t $S calibrate "$OUT/calib_broad.h5" --objective A --top 10 --apply "$BROADSPEC" -o "$W/broad0.toml"
  t $S calibrate "$OUT/calib.h5" --objective A --top 1 $SERVO --apply "$W/broad0.toml" -o "$W/broad.toml"
  pack
  t $G sweep "$W/refined.toml" -o "$OUT/refined.h5" -q
  t $G plot "$OUT/refined.h5" --stat mean -o "$W/refined_mean.png"
  t $G plot "$OUT/refined.h5" --stat survival -o "$W/refined_survival.png"
  pack
  if [ "${SEED1:-1}" = 1 ] && [ "$(left)" -gt 250 ]; then  # the replicates issue: the same grid at another seed
    t $G sweep "$W/refined.toml" --seed 1 -o "$OUT/refined_s1.h5" -q
    t $G compare "$OUT/refined.h5" "$OUT/refined_s1.h5" -o "$W/refined_s1_vs_s0.png"
    pack
  fi
  if [ "$(left)" -gt 200 ]; then
    t $G sweep "$W/broad.toml" -o "$OUT/broad.h5" -q
    t $G plot "$OUT/broad.h5" --stat mean -o "$W/broad_mean.png"
    t $G plot "$OUT/broad.h5" --stat survival -o "$W/broad_survival.png"
  fi
  B=""; [ -f "$OUT/broad.h5" ] && B="--broad $OUT/broad.h5"
  t $S table --refined "$OUT/refined.h5" $B --json "$W/table.json"
  t $G regions "$OUT/refined.h5" --min-size 2
  [ -f "$OUT/broad.h5" ] && t $G regions "$OUT/broad.h5" --min-size 2
  mv "$OUT/calib_broad.h5" "$W/" 2>/dev/null; pack
fi
if [ "$PHASE" = core ]; then
  t $G sweep "$CALSPEC" -o "$OUT/calib.h5" -q
  t $S calibrate "$OUT/calib.h5" --objective B --top 5
  t $S calibrate "$OUT/calib.h5" --objective A --top 10 --apply "$REFSPEC" -o "$W/refined.toml"
  pack
  REF_T0=$(date +%s)
  t $G sweep "$W/refined.toml" -o "$OUT/refined.h5" -q
  REF_S=$(($(date +%s) - REF_T0))
  for st in mean survival ci; do t $G plot "$OUT/refined.h5" --stat $st -o "$W/refined_$st.png"; done
  t $S table --refined "$OUT/refined.h5" --json "$W/table_refined.json"
  t $G regions "$OUT/refined.h5" --min-size 2
  pack
  # the seed-1 repeat only where the seed-0 map's own time (plus 20 s) is left: a cut one is lost
  if [ "$(left)" -gt $((REF_S + 20)) ]; then
    t timeout $(($(left) - 20)) $G sweep "$W/refined.toml" --seed 1 -o "$OUT/refined_s1.h5" -q
    t $G compare "$OUT/refined.h5" "$OUT/refined_s1.h5" -o "$W/refined_s1_vs_s0.png"
    pack
  else
    echo "== skipped the seed-1 repeat: $(left) s left, the seed-0 map took $REF_S s" | tee -a "$LOG"
  fi
  cmaes "$OUT/calib.h5" "$OUT/refined.h5" ${NS:-4}
  pack
fi
if [ "$PHASE" = broad ]; then
  CALIB=${CALIB:?CALIB: the calibration file of PHASE=core}
  t $S calibrate "$CALIB" --objective A --top 1 $SERVO --apply "$BCALSPEC" -o "$W/calib_broad.toml"
  t $G sweep "$W/calib_broad.toml" -o "$OUT/calib_broad.h5" -q
  t $S calibrate "$OUT/calib_broad.h5" --objective B --top 5
  t $S calibrate "$OUT/calib_broad.h5" --objective A --top 10 --apply "$BROADSPEC" -o "$W/broad0.toml"
  t $S calibrate "$CALIB" --objective A --top 1 $SERVO --apply "$W/broad0.toml" -o "$W/broad.toml"
  pack
  t timeout $(($(left) - 20)) $G sweep "$W/broad.toml" -o "$OUT/broad.h5" -q
  for st in mean survival; do t $G plot "$OUT/broad.h5" --stat $st -o "$W/broad_$st.png"; done
  t $G regions "$OUT/broad.h5" --min-size 2
  [ -n "${REFINED:-}" ] && t $S table --refined "$REFINED" --broad "$OUT/broad.h5" --json "$W/table.json"
  pack
  [ -n "${NS2:-}" ] && cmaes "$CALIB" "${REFINED:-}" $NS2 && pack
fi
if [ "$PHASE" = maps ]; then  # the shipped (calibrated) specs, no calibration: refined, broad, then seed 1
  t $G sweep "$REFSPEC" -o "$OUT/refined.h5" -q
  [ "$(left)" -gt 120 ] && t $G sweep "$BROADSPEC" -o "$OUT/broad.h5" -q
  B=""; [ -f "$OUT/broad.h5" ] && B="--broad $OUT/broad.h5"
  t $S table --refined "$OUT/refined.h5" $B --json "$W/table.json"
  for f in refined broad; do [ -f "$OUT/$f.h5" ] && for st in mean survival; do
    t $G plot "$OUT/$f.h5" --stat $st -o "$W/${f}_$st.png"; done; done
  t $G regions "$OUT/refined.h5" --min-size 2
  [ -f "$OUT/broad.h5" ] && t $G regions "$OUT/broad.h5" --min-size 2
  pack
  if [ "$(left)" -gt 110 ]; then
    t timeout $(($(left) - 20)) $G sweep "$REFSPEC" --seed 1 -o "$OUT/refined_s1.h5" -q
    t $G compare "$OUT/refined.h5" "$OUT/refined_s1.h5" -o "$W/refined_s1_vs_s0.png"
    pack
  fi
fi
if [ "$PHASE" = cmaes ]; then  # CMA-ES with the shipped (calibrated) spec at each n of $NS, against grid $GRID
  GRID=${GRID:-}
  # the grid minima re-evaluated on 32 fresh rollouts (the grid's own replicates flatter its best)
  REF=""
  if [ -n "$GRID" ] && [ "${REEVAL:-1}" = 1 ]; then
    t python3 benchmarks/cmaes_replicates_report.py "$GRID" --reference-spec "$REFSPEC" -o "$W/reference.toml"
    t timeout $(($(left) - 10)) $G sweep "$W/reference.toml" -o "$OUT/reference.h5" -q
    [ -f "$OUT/reference.h5" ] && REF="--reference $OUT/reference.h5"
  fi
  for n in ${NS:-4}; do
    if [ "$(left)" -lt "${NEED:-90}" ]; then echo "== skipped cmaes n=$n: $(left) s left" | tee -a "$LOG"; continue; fi
    pop=(); [ -n "${POP:-}" ] && pop=(-e "s/^popsize = .*/popsize = $POP/")
    sed -e "s/^max_evals = .*/max_evals = $((${TOTAL_EVALS:-24000} / n))/" -e "s/^n = .*/n = $n/" "${pop[@]}" \
      "${CMASPEC:-sweeps/minitaur_refined_cmaes_replicates.toml}" > "$W/cmaes_n$n.toml"
    t timeout -k 5 $(($(left) - 15)) $G optimize "$W/cmaes_n$n.toml" -o "$OUT/cmaes_n$n.h5" -q
  done
  [ -n "$GRID" ] && t python3 benchmarks/cmaes_replicates_report.py "$GRID" "$OUT"/cmaes_n*.h5 $REF \
    --json "$W/cmaes_report.json"
  pack
fi
if [ "$PHASE" = grid ]; then  # the refined grid at seed 0, its minima re-evaluated, CMA-ES files $CMAES reported
  t timeout $(($(left) - 10)) $G sweep "$REFSPEC" -o "$OUT/refined.h5" -q
  t $S table --refined "$OUT/refined.h5" --json "$W/table_refined.json"
  t python3 benchmarks/cmaes_replicates_report.py "$OUT/refined.h5" --reference-spec "$REFSPEC" -o "$W/reference.toml"
  t timeout $(($(left) - 10)) $G sweep "$W/reference.toml" -o "$OUT/reference.h5" -q
  # shellcheck disable=SC2086
  [ -n "${CMAES:-}" ] && t python3 benchmarks/cmaes_replicates_report.py "$OUT/refined.h5" $CMAES \
    --reference "$OUT/reference.h5" --json "$W/cmaes_report.json"
  pack
fi
if [ "$PHASE" = sensitivity ]; then
  CAL=${CAL:?CAL: a refined spec with the calibrated values}
  python3 benchmarks/minitaur_sensitivity.py "$CAL" --out "$W" --size "$SIZE" --replicates 4 > "$W/list.txt" || exit 2
  while read -r name spec; do
    if [ -n "${ONLY:-}" ] && [[ " $ONLY " != *" $name "* ]]; then continue; fi
    if [ "$(left)" -lt 60 ]; then echo "== skipped $name: $(left) s left" | tee -a "$LOG"; continue; fi
    t $G sweep "$spec" -o "$W/$name.sens.h5" -q ${CHUNK:+--chunk $CHUNK}
    t $S table --refined "$W/$name.sens.h5" --json "$W/$name.json"
    pack
  done < "$W/list.txt"
  python3 benchmarks/minitaur_sensitivity.py "$CAL" --out "$W" --report | tee -a "$LOG"
  pack
fi
if [ "$PHASE" = place ]; then
  python3 benchmarks/minitaur_broad_place.py --out "$W/place" --size "$SIZE" --replicates 4 > "$W/place_list.txt" || exit 2
  while read -r name spec; do
    if [ "$(left)" -lt 60 ]; then echo "== skipped $name: $(left) s left" | tee -a "$LOG"; continue; fi
    t $G sweep "$spec" -o "$OUT/place_$name.h5" -q ${CHUNK:+--chunk $CHUNK}
    t $S table --refined "$OUT/place_$name.h5" --json "$W/place/$name.json"
    pack
  done < "$W/place_list.txt"
  python3 benchmarks/minitaur_broad_place.py --out "$W/place" --size "$SIZE" --report | tee -a "$LOG"
  pack
fi
