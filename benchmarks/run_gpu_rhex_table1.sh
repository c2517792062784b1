#!/bin/bash
# GPU calls for RHex's Table I as the seed ran it (gaitjax/studies/rhex.py): the f_e and the f_s
# optimisation of sweeps/rhex_walk_fe.toml / rhex_walk_fs.toml (10 Nelder-Mead descents each from
# perturbed hand-made starts, 8 m trials, two per experiment), then 'gaitjax study rhex --only
# table1' on both files (every descent's best and the start re-evaluated on $REPS fresh trials,
# successes by the rule the study states). From the repo root, carry [".whl"].
# The descents are cut by wall clock to fit one call: each optimisation runs a copy of its spec
# with '[optimize] timeout = $OPT_T' (s; the runs stop after the generation that passes it, their
# bests are still re-evaluated and stored), and MAXE, if set, overrides max_evals. Nothing is
# started once fewer than the seconds it needs are left of $BUDGET.
# env: OUT (results), SITE=/tmp/site, BUDGET=550, OPT_T=120, REPS=32, MAXE, SUF (_cpu: the CPU-sized
# specs, to try the script small), CRITERIA ("fe fs": the optimisations to run), FE_AFTER /
# FS_AFTER (an optimisation file of an earlier call, carried: used as is, not rerun),
# STUDY=1 (0: the optimisations alone). Logs: $OUT/table1.log.
# STOP_AFTER (s): instead of the timeout copy, the shipped spec itself with 'gaitjax optimize
# --stop-after $STOP_AFTER', so the descents pause resumable and a later call goes on with them
# (the spec's whole budget over several calls); FE_RESUME / FS_RESUME: a paused file of an
# earlier call (carried), copied to $OUT/rhex_walk_<c>.h5 and continued. The study runs only
# on files that are complete.
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:-/tmp/rhex_table1_out}; SITE=${SITE:-/tmp/site}
BUDGET=${BUDGET:-550}; T0=$(date +%s)
OPT_T=${OPT_T:-120}; REPS=${REPS:-32}; MAXE=${MAXE:-}; SUF=${SUF:-}
mkdir -p "$OUT"; W=${W:-/tmp/rhex_table1_work}; mkdir -p "$W"
LOG=$OUT/table1.log
. benchmarks/gpu_env.sh
git rev-parse HEAD 2>/dev/null | tee -a "$LOG"
left() { echo $((BUDGET - $(date +%s) + T0)); }
# an optimisation needs its compile (~60 s), $OPT_T s of descents and the re-evaluation; the study ~90 s
NEED_OPT=$((OPT_T + 100)); NEED_STUDY=90
AFTER=""
[ -n "${FE_AFTER:-}" ] && AFTER="$AFTER --fe-after $FE_AFTER"
[ -n "${FS_AFTER:-}" ] && AFTER="$AFTER --fs-after $FS_AFTER"
complete() { python3 -c "import h5py, sys; sys.exit(0 if int(h5py.File(sys.argv[1], 'r').attrs['complete']) else 1)" "$1" 2>/dev/null; }
for c in ${CRITERIA:-fe fs}; do
  if [ -n "${STOP_AFTER:-}" ]; then
    spec="sweeps/rhex_walk_$c$SUF.toml"
    var="${c^^}_RESUME"; res=${!var:-}  # FE_RESUME / FS_RESUME
    [ -n "$res" ] && [ -f "$res" ] && cp "$res" "$OUT/rhex_walk_$c.h5" && echo "== resuming $res" | tee -a "$LOG"
    lim=$(( $(left) - NEED_STUDY - 20 ))  # what is left, the study kept
    if [ "$lim" -lt 90 ]; then
      echo "== skipped the $c optimisation: $(left) s left of $BUDGET" | tee -a "$LOG"; continue
    fi
    [ "$lim" -gt "$STOP_AFTER" ] && lim=$STOP_AFTER
    t $G optimize "$spec" -o "$OUT/rhex_walk_$c.h5" -q --stop-after "$lim" ${MAXE:+--max-evals $MAXE}
  else
    # the timeout goes into a copy of the spec (it is part of what the results file records)
    sed "s/^\[optimize\]\$/[optimize]\ntimeout = $OPT_T/" "sweeps/rhex_walk_$c$SUF.toml" > "$W/rhex_walk_$c.toml"
    if [ "$(left)" -lt $((NEED_OPT + NEED_STUDY)) ]; then
      echo "== skipped the $c optimisation: $(left) s left of $BUDGET" | tee -a "$LOG"; continue
    fi
    t $G optimize "$W/rhex_walk_$c.toml" -o "$OUT/rhex_walk_$c.h5" -q ${MAXE:+--max-evals $MAXE}
  fi
  if [ -f "$OUT/rhex_walk_$c.h5" ] && complete "$OUT/rhex_walk_$c.h5"; then
    AFTER="$AFTER --$c-after $OUT/rhex_walk_$c.h5"
  else
    echo "== $OUT/rhex_walk_$c.h5 not complete: no study of it in this call" | tee -a "$LOG"
  fi
done
[ -z "$AFTER" ] && [ -n "${STOP_AFTER:-}" ] && { echo "== nothing complete to study" | tee -a "$LOG"; exit 0; }
[ "${STUDY:-1}" = 1 ] || exit 0
if [ "$(left)" -lt "$NEED_STUDY" ]; then
  echo "== skipped the study: $(left) s left of $BUDGET" | tee -a "$LOG"; exit 0
fi
# shellcheck disable=SC2086
t $G study rhex --only table1 -o "$OUT/rhex_table1.h5" --replicates "$REPS" $AFTER
echo "== $(( $(date +%s) - T0 )) s of $BUDGET" | tee -a "$LOG"
