#!/usr/bin/env bash
# The main job on the built-in synthetic data (README's first command).
set -euo pipefail
cd "$(dirname "$0")/.."
VP=.venv/bin/volpipe
$VP synth --resolution 64 --timesteps 3 --out data/synth
$VP info "$(ls data/synth/pv_insitu_*.vti | head -n 1)"
