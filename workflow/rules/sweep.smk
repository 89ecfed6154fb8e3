# The speed/accuracy sweep (issue 8), a workflow of its own:
#   snakemake -s workflow/rules/sweep.smk --configfile configs/sweeps/default.yaml -c2
# One job per reference, point and peer; timed jobs take all cores so they run one at a
# time (their timings are not disturbed by each other). Logic lives in volpipe.sweep.
import os
import sys

from volpipe.sweep import load_sweep, peers, points

SWEEP_CONFIG = (workflow.overwrite_configfiles or ["configs/sweeps/default.yaml"])[0]
if not config:
    configfile: SWEEP_CONFIG
SW = load_sweep(dict(config), source=str(SWEEP_CONFIG))
SW_OUT = f"{SW['out_dir']}/{SW['name']}"
SW_LOGS = f"{SW['logs_dir']}/{SW['name']}"
SW_POINTS = [p["id"] for p in points(SW)]
SW_PEERS = [p["id"] for p in peers(SW)]
shell.prefix(f"export PATH={os.path.dirname(sys.executable)}:$PATH; ")


wildcard_constraints:
    tid=r"\d+",
    pid=r"[A-Za-z0-9_.-]+",


rule sweep_all:
    default_target: True
    input:
        f"{SW_OUT}/summary.json",


rule sweep_reference:
    output:
        exr=f"{SW_OUT}/t{{tid}}/reference.exr",
        json=f"{SW_OUT}/t{{tid}}/reference.json",
    log:
        f"{SW_LOGS}/reference_t{{tid}}.log",
    params:
        config=SWEEP_CONFIG,
    threads: workflow.cores
    shell:
        "NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep reference {params.config:q} "
        "--timestep {wildcards.tid} --exr {output.exr:q} --json {output.json:q} > {log} 2>&1"


rule sweep_point:
    input:
        ref=f"{SW_OUT}/t{{tid}}/reference.exr",
    output:
        f"{SW_OUT}/t{{tid}}/points/{{pid}}.json",
    log:
        f"{SW_LOGS}/point_t{{tid}}_{{pid}}.log",
    params:
        config=SWEEP_CONFIG,
    threads: workflow.cores
    shell:
        "NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep point {params.config:q} "
        "--id {wildcards.pid} --timestep {wildcards.tid} --reference {input.ref:q} "
        "--out {output:q} > {log} 2>&1"


rule sweep_peer:
    input:
        ref=f"{SW_OUT}/t{{tid}}/reference.exr",
    output:
        f"{SW_OUT}/t{{tid}}/peers/{{pid}}.json",
    log:
        f"{SW_LOGS}/peer_t{{tid}}_{{pid}}.log",
    params:
        config=SWEEP_CONFIG,
    threads: workflow.cores
    shell:
        "OMP_NUM_THREADS={threads} NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep peer "
        "{params.config:q} --id {wildcards.pid} --timestep {wildcards.tid} "
        "--reference {input.ref:q} --out {output:q} > {log} 2>&1"


rule sweep_collect:
    input:
        points=expand(f"{SW_OUT}/t{{tid}}/points/{{pid}}.json", tid=SW["timesteps"], pid=SW_POINTS),
        peers=expand(f"{SW_OUT}/t{{tid}}/peers/{{pid}}.json", tid=SW["timesteps"], pid=SW_PEERS),
    output:
        summary=f"{SW_OUT}/summary.json",
        csv=f"{SW_OUT}/results.csv",
        table=f"{SW_OUT}/table.md",
        pareto=f"{SW_OUT}/pareto.png",
    log:
        f"{SW_LOGS}/collect.log",
    params:
        config=SWEEP_CONFIG,
        out_dir=lambda w, output: os.path.dirname(output.summary),
    shell:
        "python -m volpipe.cli sweep collect {params.config:q} --out-dir {params.out_dir:q} "
        "{input.points:q} {input.peers:q} > {log} 2>&1"
