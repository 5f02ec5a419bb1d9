#!/usr/bin/env bash
# One command that measures a GPU (issue 19): builds .venv from pyproject.toml as the Makefile does (on a
# fresh machine with only the repository), makes jax see the GPU, and runs scripts/bench/bench_gpu.py, which
# writes bench_gpu.json in scripts/results/ (its docstring says what it measures).
#
#   bash scripts/bench/bench_gpu.sh [bench_gpu.py options]     e.g. --quick, --budget 300, --n 64 128
#
# On a machine with several GPUs every cell also runs the `sharded` case (one scene across all the GPUs
# that divide n, `devices=`, against one GPU; docs/devices.md); on one GPU it is skipped with a note.
# The figures of docs/devices.md at n = 256 and 512 in float32 (every case of those cells, sharded included):
#
#   bash scripts/bench/bench_gpu.sh --n 256 512 --dtypes float32 --budget 600
#
# On a machine with an NVIDIA GPU, jax needs its CUDA plugin in the venv:
#
#   .venv/bin/pip install -U "jax[cuda12]"
#
# This script does that itself when `nvidia-smi` exists and jax sees no GPU, by default pinned to the jax
# already installed ("jax[cuda12]==X.Y.Z": the plugin matching it, the project's jax unchanged).
# Environment:
#   PYTHON=python3           the interpreter that creates .venv (as in the Makefile)
#   JAXROD_GPU_INSTALL=0     never install the plugin (default: auto, as above)
#   JAXROD_JAX_CUDA='...'    what to pip install instead, e.g. '-U jax[cuda12]' or 'jax[cuda13]'
# A failed install (offline, no wheel for this machine) prints a message, and the benchmark runs on
# whatever backend jax has: bench_gpu.json records it (backend, device_kind).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."

PYTHON=${PYTHON:-python3}
VENV=.venv
PY=$VENV/bin/python
STAMP=$VENV/.installed

# The Makefile's $(STAMP) rule (`make .venv`), the same stamp, so that make finds it up to date after.
if [ ! -f "$STAMP" ] || [ pyproject.toml -nt "$STAMP" ]; then
    echo "bench_gpu.sh: building $VENV from pyproject.toml"
    test -x "$PY" || "$PYTHON" -m venv "$VENV"
    "$PY" -m pip install --quiet --upgrade pip
    "$PY" -m pip install --quiet -e '.[dev]'
    touch "$STAMP"
fi

jax_sees_gpu() {
    "$PY" -c 'import jax, sys; sys.exit(0 if any(d.platform == "gpu" for d in jax.devices()) else 1)' \
        >/dev/null 2>&1
}

if [ "${JAXROD_GPU_INSTALL:-auto}" != 0 ] && command -v nvidia-smi >/dev/null 2>&1 && ! jax_sees_gpu; then
    jax_version=$("$PY" -c 'import jax; print(jax.__version__)')
    read -r -a requirement <<<"${JAXROD_JAX_CUDA:-jax[cuda12]==$jax_version}"
    echo "bench_gpu.sh: nvidia-smi found but jax $jax_version sees no GPU: pip install ${requirement[*]}"
    echo "             (JAXROD_GPU_INSTALL=0 skips this; JAXROD_JAX_CUDA='...' installs something else)"
    if "$PY" -m pip install --quiet --retries 1 --timeout 30 "${requirement[@]}"; then
        jax_sees_gpu || echo "bench_gpu.sh: installed, but jax still sees no GPU (driver or CUDA too old?);" \
            "running on jax's backend"
    else
        echo "bench_gpu.sh: could not install ${requirement[*]} (offline? no wheel for this machine?);" \
            "running on jax's backend"
    fi
fi

"$PY" -c 'import jax; d = jax.devices()[0]
print(f"bench_gpu.sh: jax {jax.__version__}, backend {jax.default_backend()}, device {d.device_kind}")'
exec "$PY" scripts/bench/bench_gpu.py "$@"
