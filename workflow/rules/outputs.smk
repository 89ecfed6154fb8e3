# Products of the frames: animations (MP4 H.264 yuv420p, GIF) and contact sheets.


rule animate:
    input:
        lambda w: plan.frame_paths(CFG, w.scene, w.run),
    output:
        f"{REPORTS}/{{scene}}/{{run}}/{{scene}}_{{run}}.{{fmt}}",
    params:
        labels=rf.labels(CFG, "animate"),
        meta=rf.products_meta(CFG),
        fps=CFG["animate"]["fps"],
        crf=CFG["animate"]["crf"],
    log:
        f"{LOGS}/animate/{{scene}}_{{run}}_{{fmt}}.log",
    shell:
        "python -m volpipe.cli animate {input:q} --out {output:q} --fps {params.fps} "
        "--crf {params.crf} --labels-json {params.labels:q} --meta-json {params.meta:q} "
        "> {log} 2>&1"


rule contact_sheet:
    input:
        lambda w: plan.frame_paths(CFG, w.scene, w.run, first_camera_only=True),
    output:
        f"{REPORTS}/{{scene}}/{{run}}/{{scene}}_{{run}}_sheet.png",
    params:
        labels=rf.labels(CFG, "contact_sheet"),
        meta=rf.products_meta(CFG),
        title=lambda w: f"{w.scene} - {w.run} ({NAME})",
        columns=CFG["contact_sheet"]["columns"],
        tile=CFG["contact_sheet"]["tile_width"],
        bg=" ".join(map(str, CFG["contact_sheet"]["background"])),
    log:
        f"{LOGS}/contact_sheet/{{scene}}_{{run}}.log",
    shell:
        "python -m volpipe.cli contact-sheet {input:q} --out {output:q} "
        "--columns {params.columns} --tile-width {params.tile} --title {params.title:q} "
        "--labels-json {params.labels:q} --background {params.bg} --meta-json {params.meta:q} "
        "> {log} 2>&1"
