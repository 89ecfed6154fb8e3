# Render: one job per scene x run x timestep (x camera for orbit scenes). The job spec
# (concrete scene after overrides and keyframes, range modes, orbit camera) is a param,
# so editing one scene changes only that scene's params and re-renders only its frames.


rule render:
    input:
        unpack(rf.render_inputs(CFG, gradients=True)),
    output:
        **rf.render_outputs(CFG, f"{REPORTS}/{{scene}}/{{run}}/frames/{{tid}}"),
    params:
        spec=rf.render_spec(CFG),
        store=lambda w, input: os.path.dirname(input.store),
        extra=rf.render_extra,
    log:
        f"{LOGS}/render/{{scene}}_{{run}}_{{tid}}.log",
    threads: CFG["render"]["threads"]
    resources:
        mem_mb=lambda w: plan.mem_mb_render(CFG, w.scene, w.run),
        runtime=CFG["resources"]["runtime_min"],
    shell:
        "NUMBA_NUM_THREADS={threads} python -m volpipe.cli workflow render "
        "--spec {params.spec:q} --store {params.store} --out {output.png:q} "
        "--json {output.json:q} {params.extra} > {log} 2>&1"


use rule render as render_orbit with:
    output:
        **rf.render_outputs(CFG, f"{REPORTS}/{{scene}}/{{run}}/frames/{{tid}}_c{{cam}}"),
    log:
        f"{LOGS}/render/{{scene}}_{{run}}_{{tid}}_c{{cam}}.log",
