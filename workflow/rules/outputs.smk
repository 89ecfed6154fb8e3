# Products of the frames: animations (MP4 H.264 yuv420p, GIF), contact sheets, the
# composed figures and the legend image.


rule animate:
    input:
        frames=lambda w: plan.frame_paths(CFG, w.scene, w.run),
        legend=rf.legend_input(CFG, "animate"),
    output:
        f"{REPORTS}/{{scene}}/{{run}}/{{scene}}_{{run}}.{{fmt}}",
    params:
        labels=rf.labels(CFG, "animate"),
        meta=rf.products_meta(CFG),
        fps=CFG["animate"]["fps"],
        crf=CFG["animate"]["crf"],
        legend=rf.legend_arg,
    log:
        f"{LOGS}/animate/{{scene}}_{{run}}_{{fmt}}.log",
    shell:
        "python -m volpipe.cli animate {input.frames:q} --out {output:q} --fps {params.fps} "
        "--crf {params.crf} --labels-json {params.labels:q} --meta-json {params.meta:q} "
        "{params.legend} > {log} 2>&1"


rule contact_sheet:
    input:
        frames=lambda w: plan.frame_paths(CFG, w.scene, w.run, first_camera_only=True),
        legend=rf.legend_input(CFG, "contact_sheet"),
    output:
        f"{REPORTS}/{{scene}}/{{run}}/{{scene}}_{{run}}_sheet.png",
    params:
        labels=rf.labels(CFG, "contact_sheet"),
        meta=rf.products_meta(CFG),
        title=lambda w: f"{w.scene} - {w.run} ({NAME})",
        columns=CFG["contact_sheet"]["columns"],
        tile=CFG["contact_sheet"]["tile_width"],
        bg=" ".join(map(str, CFG["contact_sheet"]["background"])),
        legend=rf.legend_arg,
    log:
        f"{LOGS}/contact_sheet/{{scene}}_{{run}}.log",
    shell:
        "python -m volpipe.cli contact-sheet {input.frames:q} --out {output:q} "
        "--columns {params.columns} --tile-width {params.tile} --title {params.title:q} "
        "--labels-json {params.labels:q} --background {params.bg} --meta-json {params.meta:q} "
        "{params.legend} > {log} 2>&1"


# One composed figure per scene and run (`figure` in the config): a row of timesteps
# with labels and the legends, as PDF/SVG (vector text) and PNG (the report shows it).
rule scene_figure:
    input:
        unpack(rf.scene_figure_inputs(CFG)),
    output:
        [f"{REPORTS}/{{scene}}/{{run}}/{{scene}}_{{run}}_figure.{f}" for f in CFG["figure"]["formats"]],
    params:
        args=rf.scene_figure_args(CFG),
    log:
        f"{LOGS}/figure/{{scene}}_{{run}}.log",
    shell:
        "python -m volpipe.cli workflow figure {params.args} > {log} 2>&1"


# The scene's legends as one image, appended below animation frames and contact sheets
# when `animate.legend` / `contact_sheet.legend` is on (transfer functions of the
# figure timestep, as the transfer-function figures).
rule legend:
    input:
        unpack(rf.figure_inputs(CFG, "tf")),
    output:
        f"{REPORTS}/{{scene}}/{{run}}/figures/legend.png",
    params:
        spec=rf.figure_spec(CFG),
        store=lambda w, input: os.path.dirname(input.store),
    log:
        f"{LOGS}/figures/{{scene}}_{{run}}_legend.log",
    shell:
        "python -m volpipe.cli workflow legend --spec {params.spec:q} --store {params.store} "
        "--stats {input.stats:q} --out {output:q} > {log} 2>&1"
