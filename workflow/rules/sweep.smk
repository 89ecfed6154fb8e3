# The speed/accuracy sweep (issue 8), a workflow of its own:
#   snakemake -s workflow/rules/sweep.smk --configfile configs/sweeps/default.yaml -c2
# One job per reference, point and peer; timed jobs take all cores so they run one at a
# time (their timings are not disturbed by each other). Logic lives in volpipe.sweep.
# A config with `scenes` gets one reference/points/peers/collect per scene under
# <out>/<scene>/, and collect_scenes writes the sweep's summary.json (the cheapest-time table,
# the wall time) from theirs. A one-scene config keeps its outputs directly under <out>/.
import os
import sys
import time

from volpipe.sweep import load_sweep, peers, points, scene_names, select_scene

SWEEP_CONFIG = (workflow.overwrite_configfiles or ["configs/sweeps/default.yaml"])[0]
if not config:
    configfile: SWEEP_CONFIG
SW = load_sweep(dict(config), source=str(SWEEP_CONFIG))
SW_OUT = f"{SW['out_dir']}/{SW['name']}"
SW_LOGS = f"{SW['logs_dir']}/{SW['name']}"
SW_SCENES = scene_names(SW)
SW_STARTED = time.time()  # the sweep's wall time runs from here (summary.json)
# per scene: its points and peers; the one-scene sweep is the scene "" (no path level)
SW_BY_SCENE = {s: select_scene(SW, s) for s in SW_SCENES} or {"": SW}
SW_POINTS = {s: [p["id"] for p in points(c)] for s, c in SW_BY_SCENE.items()}
SW_PEERS = {s: [p["id"] for p in peers(c)] for s, c in SW_BY_SCENE.items()}
# output and log folders of a scene's jobs: {scene} is a wildcard only with `scenes`
PFX = f"{SW_OUT}/{{scene}}" if SW_SCENES else SW_OUT
LPFX = f"{SW_LOGS}/{{scene}}" if SW_SCENES else SW_LOGS
shell.prefix(f"export PATH={os.path.dirname(sys.executable)}:$PATH; ")


def _scene(w):
    return getattr(w, "scene", "")


def _scene_arg(w):
    return f"--scene {w.scene}" if _scene(w) else ""


wildcard_constraints:
    tid=r"\d+",
    pid=r"[A-Za-z0-9_.-]+",
    scene="|".join(SW_SCENES) or "-",


rule sweep_all:
    default_target: True
    input:
        f"{SW_OUT}/summary.json",


rule sweep_reference:
    output:
        exr=PFX + "/t{tid}/reference.exr",
        json=PFX + "/t{tid}/reference.json",
    log:
        LPFX + "/reference_t{tid}.log",
    params:
        config=SWEEP_CONFIG,
        scene=_scene_arg,
    threads: workflow.cores
    shell:
        "NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep reference {params.config:q} "
        "{params.scene} "
        "--timestep {wildcards.tid} --exr {output.exr:q} --json {output.json:q} > {log} 2>&1"


rule sweep_point:
    input:
        ref=PFX + "/t{tid}/reference.exr",
    output:
        PFX + "/t{tid}/points/{pid}.json",
    log:
        LPFX + "/point_t{tid}_{pid}.log",
    params:
        config=SWEEP_CONFIG,
        scene=_scene_arg,
    threads: workflow.cores
    shell:
        "NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep point {params.config:q} "
        "{params.scene} "
        "--id {wildcards.pid} --timestep {wildcards.tid} --reference {input.ref:q} "
        "--out {output:q} > {log} 2>&1"


rule sweep_peer:
    input:
        ref=PFX + "/t{tid}/reference.exr",
    output:
        PFX + "/t{tid}/peers/{pid}.json",
    log:
        LPFX + "/peer_t{tid}_{pid}.log",
    params:
        config=SWEEP_CONFIG,
        scene=_scene_arg,
    threads: workflow.cores
    shell:
        "OMP_NUM_THREADS={threads} NUMBA_NUM_THREADS={threads} python -m volpipe.cli sweep peer "
        "{params.config:q} {params.scene} --id {wildcards.pid} --timestep {wildcards.tid} "
        "--reference {input.ref:q} --out {output:q} > {log} 2>&1"


def _records(w):
    s = _scene(w)
    d = f"{SW_OUT}/{s}" if s else SW_OUT
    return {"points": expand("{d}/t{tid}/points/{pid}.json", d=d, tid=SW["timesteps"],
                             pid=SW_POINTS[s]),
            "peers": expand("{d}/t{tid}/peers/{pid}.json", d=d, tid=SW["timesteps"],
                            pid=SW_PEERS[s]),
            "refs": expand("{d}/t{tid}/reference.json", d=d, tid=SW["timesteps"])}


rule sweep_collect:
    input:
        unpack(_records),
    output:
        summary=PFX + "/summary.json",
        csv=PFX + "/results.csv",
        table=PFX + "/table.md",
        pareto=PFX + "/pareto.png",
    log:
        LPFX + "/collect.log",
    params:
        config=SWEEP_CONFIG,
        scene=_scene_arg,
        out_dir=lambda w, output: os.path.dirname(output.summary),
    shell:
        "python -m volpipe.cli sweep collect {params.config:q} {params.scene} "
        "--out-dir {params.out_dir:q} --references {input.refs:q} -- "
        "{input.points:q} {input.peers:q} > {log} 2>&1"


if SW_SCENES:

    rule sweep_collect_scenes:
        input:
            expand(f"{SW_OUT}/{{scene}}/summary.json", scene=SW_SCENES),
        output:
            summary=f"{SW_OUT}/summary.json",
            table=f"{SW_OUT}/table.md",
        log:
            f"{SW_LOGS}/collect_scenes.log",
        params:
            config=SWEEP_CONFIG,
            pairs=" ".join(f"{s}={SW_OUT}/{s}/summary.json" for s in SW_SCENES),
            started=SW_STARTED,
        shell:
            "python -m volpipe.cli sweep collect-scenes {params.config:q} --out-dir {SW_OUT:q} "
            "--started {params.started} {params.pairs} > {log} 2>&1"
