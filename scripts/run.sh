#!/usr/bin/env bash
# The main job (README's first command): the Snakemake workflow on the built-in synthetic
# data, configs/default.yaml -> reports/default/ (frames, MP4/GIF animations, contact sheets,
# VTK comparisons and the HTML report reports/default/index.html).
#   CONFIG=configs/other.yaml CORES=4 bash scripts/run.sh [extra snakemake arguments]
# Its first step compiles the config's scenes into the Numba cache (volpipe warmup, seconds
# when the cache is already warm); WARMUP=0 skips it. JOB_SERVER=0 starts every job as a
# fresh Python process instead of a fork of the job server.
set -euo pipefail
cd "$(dirname "$0")/.."
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$PWD/.numba_cache}"
export VTK_DEFAULT_OPENGL_WINDOW="${VTK_DEFAULT_OPENGL_WINDOW:-vtkEGLRenderWindow}"
export MPLBACKEND="${MPLBACKEND:-Agg}"
# Every job is a fresh Python process; with bytecode caches off each would compile the
# sources it imports again (see the Makefile).
unset PYTHONDONTWRITEBYTECODE
CONFIG="${CONFIG:-configs/default.yaml}"
CORES="${CORES:-2}"
start=$(date +%s)
if [ "${WARMUP:-1}" != 0 ]; then
    .venv/bin/python -m volpipe.cli warmup --config "$CONFIG" --jobs "$CORES"
fi
# Snakemake with the local profile; its jobs are forked from a job server that loaded
# volpipe once (volpipe/jobserver.py; JOB_SERVER=0 runs each job as a fresh process).
server=()
[ "${JOB_SERVER:-1}" != 0 ] || server=(--no-job-server)
.venv/bin/python -m volpipe.cli workflow run --cores "$CORES" "${server[@]}" "$CONFIG" -- "$@"
name=$(.venv/bin/python -c "import sys; from volpipe.workflow.config import load_config; print(load_config(sys.argv[1])['name'])" "$CONFIG")
echo "volpipe: workflow on $CONFIG finished in $(( $(date +%s) - start )) s; outputs in reports/$name/ (report: reports/$name/index.html)"
