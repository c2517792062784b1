#!/bin/bash
# One GPU call for three measurements the speed issue and RHex's Table I need, each phase against
# a baseline of the same call:
#   PHASE=cengine  the five-bar Minitaur (minitaur) and the lean five-bar (minitaur_lean) through
#                  bench_sweep.py at BATCHES, beside the C engine (mujoco.rollout on NTHREAD threads,
#                  CPU_BATCH rollouts replayed open loop) on the same machine;
#   PHASE=mjx4     the same two robots' Evaluator with MuJoCo / MJX 4.x (the wheels carried in
#                  .whl4, installed alone into SITE4: mujoco, mujoco-core, mujoco-mjx), so the table
#                  sits beside the cengine phase's 3.17 figures of the same call;
#   PHASE=latency  each of LAT_SPECS (default sweeps/rhex_round_latency.toml, 320 RHex rollouts of
#                  10 s, one Table I round's batch, and a Minitaur spec of 384 rollouts of 10 s)
#                  through the CLI with the compile cache off, once per XLA_VARIANTS line
#                  (NAME:FLAGS; the first, "default", the baseline), each in its own process so that
#                  its XLA_FLAGS apply; a variant XLA refuses is reported and skipped;
#   PHASE=solver   the same spec on SOLVER_VARIANTS of RHex's model (benchmarks/model_variants.py,
#                  through variant_fidelity.py --one; the first, "base", the baseline): does the
#                  constraint solve's loop set a round's latency?
# usage (repo root, carry [".whl", ".whl4"]; .whl4 only for mjx4):  PHASE="cengine mjx4 latency" OUT=out bash benchmarks/run_gpu_engines.sh
set -u
cd "$(dirname "$0")/.." || exit 1
OUT=${OUT:?set OUT to the folder whose files come back}
mkdir -p "$OUT"
SITE=${SITE:-/tmp/site}; SITE4=${SITE4:-/tmp/site4}
PHASE=${PHASE:-cengine}
BATCHES=${BATCHES:-32768}
DURATION=${DURATION:-1.0}
NTHREAD=${NTHREAD:-16}; CPU_BATCH=${CPU_BATCH:-1024}
ROBOTS=${ROBOTS:-"minitaur minitaur_lean"}
XLA_VARIANTS=${XLA_VARIANTS:-"default:
cmdbuf_while:--xla_gpu_enable_command_buffer=+WHILE,+CONDITIONAL
cmdbuf_off:--xla_gpu_enable_command_buffer="}
SOLVER_VARIANTS=${SOLVER_VARIANTS:-"base
ls3:opt.ls_iterations=3
it2:opt.iterations=2
it1:opt.iterations=1"}
# the latency phase's specs: RHex's round, and a Minitaur batch of the same order (384 rollouts of
# 10 s) to tell the robot's step from MJX's small-batch cost
LAT_SPECS=${LAT_SPECS:-"sweeps/rhex_round_latency.toml sweeps/minitaur_fast_bounds_10s_cpu.toml"}
LOG=${LOG:-$OUT/engines.log}
. benchmarks/gpu_env.sh

for phase in $PHASE; do
  case "$phase" in
  cengine)
    for r in $ROBOTS; do
      kinds=gaitjax; [ "$r" = minitaur ] && kinds=gaitjax,bare,cengine
      echo "== $r ($kinds), mujoco $(python3 -c 'import mujoco; print(mujoco.__version__)')" | tee -a "$LOG"
      t python3 benchmarks/bench_sweep.py --robot "$r" --kinds "$kinds" --batches "$BATCHES" \
        --duration "$DURATION" --reps 1 --nthread "$NTHREAD" --cpu-batch "$CPU_BATCH" \
        --out "$OUT/engines_${r}.json" | quiet | grep -e '^| ' -e 'rror'
    done
    ;;
  mjx4)
    if [ ! -f "$SITE4/.gaitjax_wheels" ]; then
      python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$SITE4" \
        .whl4/*.whl $(ls .whl/*.whl | grep -v -e '/mujoco-' -e '/mujoco_mjx-') 2>&1 \
        | grep -v "Running pip as the 'root' user" | tee -a "$LOG"
      touch "$SITE4/.gaitjax_wheels"
    fi
    for r in $ROBOTS; do
      PYTHONPATH=$SITE4:$PWD python3 -c "import mujoco, mujoco.mjx; print('== $r with mujoco', mujoco.__version__)" \
        2>&1 | quiet | tee -a "$LOG"
      PYTHONPATH=$SITE4:$PWD t python3 benchmarks/bench_sweep.py --robot "$r" --kinds gaitjax,bare \
        --batches "$BATCHES" --duration "$DURATION" --reps 1 --out "$OUT/engines_${r}_mjx4.json" \
        | quiet | grep -e '^| ' -e 'rror'
    done
    ;;
  latency)
    for spec in $LAT_SPECS; do
      stem=$(basename "$spec" .toml)
      while IFS= read -r v; do
        [ -z "$v" ] && continue
        name=${v%%:*}; flags=${v#*:}
        echo "== latency, $stem, $name: XLA_FLAGS='$flags'" | tee -a "$LOG"
        rm -f "$OUT/latency_${stem}_$name.h5"
        XLA_FLAGS="$flags" GAITJAX_CACHE=off t $G sweep "$spec" \
          -o "$OUT/latency_${stem}_$name.h5" --quiet | quiet | grep -e 'computed' -e 'rror' -e 'nknown' -e 'ailed'
      done <<< "$XLA_VARIANTS"
    done
    ;;
  solver)
    while IFS= read -r v; do
      [ -z "$v" ] && continue
      name=${v%%:*}
      echo "== latency, RHex variant $v" | tee -a "$LOG"
      rm -f "$OUT/latency_solver_$name.h5"
      GAITJAX_CACHE=off t python3 benchmarks/variant_fidelity.py sweeps/rhex_round_latency.toml --one "$v" \
        -o "$OUT/latency_solver_$name.h5" | quiet | grep -e 'computed' -e 'rror' -e 'constraint rows'
    done <<< "$SOLVER_VARIANTS"
    ;;
  *) echo "unknown PHASE $phase"; exit 2 ;;
  esac
done
ls -la "$OUT"
