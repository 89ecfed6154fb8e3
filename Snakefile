"""volpipe workflow: timestep files -> volume store -> renders per scene and timestep
-> animations and contact sheets -> VTK references, comparisons -> one HTML report.

    snakemake --profile workflow/profiles/local --configfile configs/default.yaml

The Snakefile only wires stages together: every rule calls the volpipe CLI, and all
planning (paths, job specs, resources) lives in volpipe.workflow. See docs/workflow.md.
"""
import json
import os
import sys

from snakemake.utils import min_version, validate

from volpipe.workflow import plan
from volpipe.workflow import rulefuncs as rf
from volpipe.workflow.config import SCHEMA_PATH, load_config, read_yaml

min_version("8.20")

if not workflow.overwrite_configfiles and not config:
    config.update(read_yaml("configs/default.yaml", what="config file"))
# volpipe's validation first: its messages name the key path, the value and what is allowed;
# then Snakemake's own, which also fills the schema's defaults into `config`.
CFG = load_config(config, configfiles=workflow.overwrite_configfiles or ["configs/default.yaml"])
validate(config, str(SCHEMA_PATH))

# Every job runs the interpreter that runs Snakemake (the project's venv): put its bin
# directory first on PATH, so `python -m volpipe.cli` in the rules is that venv's.
shell.prefix(f"export PATH={os.path.dirname(sys.executable)}:$PATH; ")
NAME = CFG["name"]
DATA = CFG["data_dir"]
REPORTS = f"{CFG['reports_dir']}/{NAME}"
LOGS = f"{CFG['logs_dir']}/{NAME}"
VARIANT = plan.store_variant(CFG)


wildcard_constraints:
    run=r"[A-Za-z0-9_-]+",
    scene=r"[A-Za-z0-9_-]+",
    tid=r"\d+",
    cam=r"\d+",
    fmt=r"mp4|gif",
    field=r"[A-Za-z0-9_+-]+",


include: "workflow/rules/data.smk"
include: "workflow/rules/render.smk"
include: "workflow/rules/outputs.smk"
include: "workflow/rules/compare.smk"


rule all:
    default_target: True
    input:
        [plan.stats_path(CFG, r) for r in CFG["runs"]],
        [
            plan.gradient_stats_path(CFG, r, t, f)
            for r in CFG["runs"]
            for f in plan.gradient_fields_for_run(CFG, r)
            for t in plan.run_ids(CFG, r)
        ],
        [
            plan.frame_paths(CFG, s, r)
            for s in CFG["scenes"]
            for r in plan.scene_runs(CFG, s)
        ],
        [
            plan.animation_path(CFG, s, r, f)
            for s in CFG["scenes"]
            for r in plan.scene_runs(CFG, s)
            for f in (CFG["animate"]["formats"] if CFG["animate"]["enabled"] else [])
        ],
        [
            plan.sheet_path(CFG, s, r)
            for s in CFG["scenes"]
            for r in plan.scene_runs(CFG, s)
            if CFG["contact_sheet"]["enabled"]
        ],
        rf.all_targets(CFG),
