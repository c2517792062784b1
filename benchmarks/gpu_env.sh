# Sourced by the run_gpu_*.sh scripts, after they set OUT, SITE and LOG: the carried wheels
# installed into $SITE, PYTHONPATH, the card and versions into $LOG, G (the gaitjax command),
# t (run a command, log its output and its wall time) and quiet (a filter: the warp notices and
# JSON lines out of a tool's output).
export PYTHONUNBUFFERED=1 TF_CPP_MIN_LOG_LEVEL=2
# (once per machine: a marker in $SITE lets two scripts started side by side share one install)
if ls .whl/*.whl >/dev/null 2>&1 && [ ! -f "$SITE/.gaitjax_wheels" ]; then
  python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$SITE" \
    .whl/*.whl 2>&1 | grep -v "Running pip as the 'root' user" | tee -a "$LOG"
  touch "$SITE/.gaitjax_wheels"
fi
export PYTHONPATH=$SITE:$PWD
nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 | tee -a "$LOG"
python3 -c "import jax, jaxlib, mujoco, numpy; print('jax', jax.__version__, 'jaxlib', jaxlib.__version__, 'mujoco', mujoco.__version__, 'numpy', numpy.__version__, jax.devices())" 2>&1 | grep -v -i warp | tee -a "$LOG"
G="python3 -m gaitjax.cli"
# (wall time in bash arithmetic: the GPU machine has no bc)
t() { local t0=$(date +%s%N); "$@" 2>&1 | grep -v -i warp | tee -a "$LOG"; local ms=$((($(date +%s%N) - t0) / 1000000)); echo "== $((ms / 1000)).$(printf %03d $((ms % 1000))) s: $*" | tee -a "$LOG"; }
quiet() { grep -v -i -e "failed to import warp" -e "failed to import mujoco_warp" -e '^{' -e '^# {'; }
