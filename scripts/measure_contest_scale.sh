#!/usr/bin/env bash
# One timestep of configs/contest-scale.yaml, job by job, as the workflow runs them: wall time
# and peak memory (GNU time) of synth, convert, gradients and the three 1024^2 renders, and
# the sizes of the input file and the store entry. docs/workflow.md ("Contest scale")
# extrapolates the whole contest from these numbers.
#   bash scripts/measure_contest_scale.sh [WORKDIR] [TIMESTEP]     (default /tmp/volpipe-cs, 21730)
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
PY="${PY:-$ROOT/.venv/bin/python}"
WORK="${1:-/tmp/volpipe-cs}"
TID="${2:-21730}"
CONFIG=configs/contest-scale.yaml
RUN=yA31
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$ROOT/.numba_cache}" MPLBACKEND="${MPLBACKEND:-Agg}"
mkdir -p "$WORK"
T="$WORK/times.tsv"
printf "job\twall_s\tpeak_rss_MB\n" > "$T"
step() {  # step NAME COMMAND...: run with GNU time, append wall time and peak RSS
    local name="$1"; shift
    /usr/bin/time -f "%e %M" -o "$WORK/.time" "$@" > "$WORK/$name.log" 2>&1
    read -r wall kb < "$WORK/.time"
    printf "%s\t%s\t%d\n" "$name" "$wall" $((kb / 1024)) | tee -a "$T"
}
id=$(printf "%05d" "$TID")
step synth "$PY" -m volpipe.cli workflow synth --model "$RUN" --resolution 300 --timestep "$TID" \
    --fields v02,v03,tev,prs --out "$WORK/input"
vti="$WORK/input/pv_insitu_300x300x300_$id.vti"
entry="$WORK/store/$id"
step convert "$PY" -m volpipe.cli convert "$vti" --out "$entry" --fields v02,v03,tev,prs \
    --run "$RUN" --timestep "$TID"
step stats "$PY" -m volpipe.cli stats "$entry" --out "$WORK/stats.json" --fields v02,v03,tev,prs
step gradients "$PY" -m volpipe.cli workflow gradients --store "$entry" --field prs \
    --cache "$entry/prs.grad.npy" --out "$entry/prs.gradient.json"
for scene in water_asteroid temperature pressure; do
    "$PY" -c "import json, sys; from volpipe.workflow import plan; from volpipe.workflow.config import load_config
cfg = load_config(sys.argv[1]); print(json.dumps(plan.job_spec(cfg, sys.argv[2], sys.argv[3], int(sys.argv[4]))))" \
        "$CONFIG" "$scene" "$RUN" "$TID" > "$WORK/$scene.spec.json"
    grad=()
    [ "$scene" = pressure ] && grad=(--gradient "prs=$entry/prs.grad.npy")
    step "render_$scene" env NUMBA_NUM_THREADS=2 "$PY" -m volpipe.cli workflow render \
        --spec "@$WORK/$scene.spec.json" --store "$entry" --stats "$WORK/stats.json" \
        --out "$WORK/$scene.png" --exr "$WORK/$scene.exr" --json "$WORK/$scene.json" "${grad[@]}"
    "$PY" -c "import json, sys; s = json.load(open(sys.argv[1]))['stats']; print(f\"  kernel {s['render_s']:.2f} s, compile/load {s['compile_s']:.2f} s\")" "$WORK/$scene.json"
done
echo "input file: $(du -m "$vti" | cut -f1) MB; store entry (4 fields + prs gradient): $(du -sm "$entry" | cut -f1) MB; frames: $(du -cm "$WORK"/*.png "$WORK"/*.exr | tail -1 | cut -f1) MB"
