#!/usr/bin/env bash
# The main job (README's first command): the Snakemake workflow on the built-in synthetic
# data, configs/default.yaml -> reports/default/ (frames, MP4/GIF animations, contact sheets,
# VTK comparisons and the HTML report reports/default/index.html).
#   CONFIG=configs/other.yaml CORES=4 bash scripts/run.sh [extra snakemake arguments]
# Its first step compiles the config's scenes into the Numba cache (volpipe warmup, seconds
# when the cache is already warm); WARMUP=0 skips it.
set -euo pipefail
cd "$(dirname "$0")/.."
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
export VTK_DEFAULT_OPENGL_WINDOW="${VTK_DEFAULT_OPENGL_WINDOW:-vtkEGLRenderWindow}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
CONFIG="${CONFIG:-configs/default.yaml}"
CORES="${CORES:-2}"
start=$(date +%s)
if [ "${WARMUP:-1}" != 0 ]; then
    .venv/bin/python -m volpipe.cli warmup --config "$CONFIG" --jobs "$CORES"
fi
.venv/bin/python -m snakemake --profile workflow/profiles/local --cores "$CORES" \
    --configfile "$CONFIG" "$@"
name=$(.venv/bin/python -c "import sys; from volpipe.workflow.config import load_config; print(load_config(sys.argv[1])['name'])" "$CONFIG")
echo "volpipe: workflow on $CONFIG finished in $(( $(date +%s) - start )) s; outputs in reports/$name/ (report: reports/$name/index.html)"
