# Comparison with pyvista/VTK and the report (issue 7): the VTK renders of a few selected
# frames (`compare` in the config, per scene overridable), their metrics and ΔE00 heatmaps
# against volpipe's frames, the report figures (transfer functions over histograms,
# colormaps with their verifier numbers) and one HTML page per config. Logic lives in
# volpipe.workflow.stages / volpipe.workflow.report; paths in volpipe.workflow.plan.


# The same job spec as the frame's render job (orbit scenes: camera 0), so VTK gets the
# same concrete scene, ranges and camera.
rule reference:
    input:
        unpack(rf.render_inputs(CFG)),
    output:
        png=report(f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}.png",
                   category="Comparison with VTK", subcategory="{scene} {run}",
                   labels={"scene": "{scene}", "run": "{run}", "timestep": "{tid}",
                           "image": "pyvista {mapper}"}),
        exr=f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}.exr",
        json=f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}.json",
    wildcard_constraints:
        mapper="gpu|fixed_point|smart",
    params:
        spec=rf.compare_spec(CFG),
        store=lambda w, input: os.path.dirname(input.store),
        stats=lambda w, input: f"--stats {input.stats}" if "stats" in input.keys() else "",
        repeats=CFG["compare"]["repeats"],
    log:
        f"{LOGS}/reference/{{scene}}_{{run}}_{{tid}}_{{mapper}}.log",
    resources:
        mem_mb=lambda w: plan.mem_mb_render(CFG, w.scene, w.run),
    shell:
        "python -m volpipe.cli workflow reference --spec {params.spec:q} --store {params.store} "
        "--mapper {wildcards.mapper} --repeats {params.repeats} {params.stats} "
        "--out {output.png:q} --exr {output.exr:q} --json {output.json:q} > {log} 2>&1"


rule compare:
    input:
        ours=rf.compared_frame(CFG, "exr"),
        ref=f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}.exr",
    output:
        metrics=f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}_metrics.json",
        heatmap=report(f"{REPORTS}/{{scene}}/{{run}}/compare/{{tid}}_{{mapper}}_de2000.png",
                       category="Comparison with VTK", subcategory="{scene} {run}",
                       labels={"scene": "{scene}", "run": "{run}", "timestep": "{tid}",
                               "image": "ΔE00 volpipe vs {mapper}"}),
    wildcard_constraints:
        mapper="gpu|fixed_point|smart",
    params:
        background=rf.compare_background(CFG),
        ppd=f"--ppd {CFG['compare']['ppd']}" if CFG["compare"]["ppd"] else "",
    log:
        f"{LOGS}/compare/{{scene}}_{{run}}_{{tid}}_{{mapper}}.log",
    shell:
        "python -m volpipe.cli compare {input.ours:q} {input.ref:q} --background {params.background} "
        "{params.ppd} --save {output.metrics:q} --heatmap {output.heatmap:q} > {log} 2>&1"


# Transfer functions over the run's histograms (1-D) and over the timestep's
# (value, |grad f|) histogram (2-D), at the first compared timestep.
rule tf_figure:
    input:
        unpack(rf.figure_inputs(CFG, "tf")),
    output:
        report(f"{REPORTS}/{{scene}}/{{run}}/figures/tf_{{field}}.png",
               category="Transfer functions", subcategory="{scene} {run}",
               labels={"scene": "{scene}", "run": "{run}", "figure": "{field} over its histogram"}),
    params:
        spec=rf.figure_spec(CFG),
        store=lambda w, input: os.path.dirname(input.store),
    log:
        f"{LOGS}/figures/{{scene}}_{{run}}_tf_{{field}}.log",
    shell:
        "python -m volpipe.cli workflow figures --spec {params.spec:q} --store {params.store} "
        "--stats {input.stats:q} --figure tf:{wildcards.field}={output:q} > {log} 2>&1"


rule tf2d_figure:
    input:
        unpack(rf.figure_inputs(CFG, "tf2d")),
    output:
        report(f"{REPORTS}/{{scene}}/{{run}}/figures/tf2d_{{field}}.png",
               category="Transfer functions", subcategory="{scene} {run}",
               labels={"scene": "{scene}", "run": "{run}",
                       "figure": "{field} over (value, |grad|)"}),
    params:
        spec=rf.figure_spec(CFG),
        store=lambda w, input: os.path.dirname(input.store),
    log:
        f"{LOGS}/figures/{{scene}}_{{run}}_tf2d_{{field}}.log",
    shell:
        "python -m volpipe.cli workflow figures --spec {params.spec:q} --store {params.store} "
        "--stats {input.stats:q} --gradient-json {wildcards.field}={input.gradient:q} "
        "--figure tf2d:{wildcards.field}={output:q} > {log} 2>&1"


if plan.colormap_names(CFG):
    rule colormap:
        output:
            png=report(f"{REPORTS}/colormaps/{{cmap}}.png", category="Colormaps"),
            json=f"{REPORTS}/colormaps/{{cmap}}.json",
        wildcard_constraints:
            cmap="|".join(plan.colormap_names(CFG)),
        params:
            name=lambda w: plan.colormap_names(CFG)[w.cmap],
        log:
            f"{LOGS}/colormap/{{cmap}}.log",
        shell:
            "python -m volpipe.cli workflow colormap {params.name:q} --out {output.png:q} "
            "--json {output.json:q} > {log} 2>&1"


rule report:
    input:
        rf.report_inputs(CFG),
    output:
        html=f"{REPORTS}/index.html",
        manifest=f"{REPORTS}/manifest.json",
    params:
        cfg=lambda w: json.dumps(CFG, default=str),
        config_path=(workflow.overwrite_configfiles or ["configs/default.yaml"])[0],
    log:
        f"{LOGS}/report.log",
    shell:
        "python -m volpipe.cli workflow report {params.cfg:q} --config-path {params.config_path:q} "
        "--out {output.html:q} --manifest {output.manifest:q} > {log} 2>&1"
