#!/bin/bash
# GPU calls for the RHex seed's Fig. 6 with its uncertainty and its slopes (Table II, section
# IV-A.3). From the repo root, carry [".whl"]. Steps, each started only while enough of $BUDGET s
# is left:
#   1. the endurance-optimised h_pl: $HPL if given (an f_e optimisation file), else a CMA-ES f_e
#      optimisation (sweeps/rhex_walk_fe_cmaes.toml, batched; $FE_SPEC to override);
#   2. the 64 x 64 x 8 coordination plane on linoleum and grass with that h_pl
#      (sweeps/rhex_coordination_plane.toml, 65536 rollouts of 9.5 s) through gaitjax study rhex
#      --only sweet-spots --hpl: sweet spots, confidence regions of the minima, the test of the
#      seed's claim, the figure; resumable (rerun to finish a plane cut short);
#   3. the slope sweeps (sweeps/rhex_slopes_climb.toml, rhex_slopes_traverse.toml, 21 angles x 16
#      replicates of 12 s each), the hand-made gaits and, with $FH / $FT (optimisation files of
#      sweeps/rhex_climb_fh.toml / rhex_traverse_ft.toml), the optimised ones.
# env: OUT (results), SITE=/tmp/site, BUDGET (s, default 550), HPL, FH, FT, PLANE (spec), W (work),
# SLOPES=1 (0: no step 3).
# Logs: $OUT/plane.log.
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:-/tmp/rhex_plane_out}; SITE=${SITE:-/tmp/site}
BUDGET=${BUDGET:-550}; T0=$(date +%s)
mkdir -p "$OUT"; W=${W:-/tmp/rhex_plane_work}; mkdir -p "$W"
pack() { tar czf "$OUT/extras.tgz" -C "$W" . 2>/dev/null; }
LOG=$OUT/plane.log
. benchmarks/gpu_env.sh
git rev-parse HEAD 2>/dev/null | tee -a "$LOG"
left() { echo $((BUDGET - $(date +%s) + T0)); }
PLANE=${PLANE:-sweeps/rhex_coordination_plane.toml}
FE_SPEC=${FE_SPEC:-sweeps/rhex_walk_fe_cmaes.toml}
HPL=${HPL:-}
# (on one H100 the f_e optimisation took 131 s with its compiles and the plane 214 s: the
# optimisation may use all but the plane's 240 s; one cut short is resumed by the next call)
if [ -z "$HPL" ]; then
  if [ "$(left)" -gt 300 ]; then
    t timeout $(($(left) - 240)) $G optimize "$FE_SPEC" -o "$OUT/fe.h5"
  fi
  if [ -f "$OUT/fe.h5" ] && python3 -c "import h5py, sys; sys.exit(0 if int(h5py.File(sys.argv[1], 'r').attrs.get('complete', 0)) else 1)" "$OUT/fe.h5"; then
    HPL=$OUT/fe.h5
  else
    echo "== the f_e optimisation did not finish: rerun with $OUT/fe.h5 carried back to resume it" | tee -a "$LOG"
  fi
fi
if [ -n "$HPL" ] && [ "$(left)" -gt 120 ]; then
  # the study resumes OUT/plane.coordination.h5; a timeout leaves a partial file to rerun into
  t timeout $(($(left) - 60)) python3 -m gaitjax.studies.rhex --only sweet-spots --coordination "$PLANE" \
    --hpl "$HPL" -o "$OUT/plane.h5" --plot "$W/plane.png"
  pack
else
  echo "== plane skipped: no h_pl file or $(left) s left" | tee -a "$LOG"
fi
SL=""
[ -n "${FH:-}" ] && SL="$SL --fh-after $FH"
[ -n "${FT:-}" ] && SL="$SL --ft-after $FT"
if [ "${SLOPES:-1}" = 1 ] && [ "$(left)" -gt 90 ]; then
  t timeout $(($(left) - 20)) python3 -m gaitjax.studies.rhex --only slopes --climb-spec sweeps/rhex_slopes_climb.toml \
    --traverse-spec sweeps/rhex_slopes_traverse.toml $SL -o "$OUT/slopes.h5"
else
  echo "== slopes skipped: $(left) s left" | tee -a "$LOG"
fi
pack
