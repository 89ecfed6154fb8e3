# The same three scenes on the real IEEE SciVis 2018 contest files (LANL deep-water asteroid
# impact): one directory per run holding pv_insitu_300x300x300_NNNNN.vti (~0.25 GB each).
# Copy this file, set runs.<run>.dir to your copies, then (see docs/workflow.md):
#   snakemake --profile workflow/profiles/slurm --configfile configs/mycontest.yaml -n
name: contest
data_dir: data/contest
runs:
  yA31:
    source: files
    dir: /data/scivis2018/yA31
    pattern: "pv_insitu_300x300x300_*.vti"
    # Every 8th output step from the impact on (~50 of 476 steps); use {ids: [...]} for a
    # hand-picked list, {} for all.
    select: {first: 4566, stride: 8}
  yB31:
    source: files
    dir: /data/scivis2018/yB31
    pattern: "pv_insitu_300x300x300_*.vti"
    select: {first: 4566, stride: 8}
convert:
  crop: null
  downsample: 1
  downsample_method: box
render:
  exr: true
  threads: 4
  set: {image.width: 1024, image.height: 1024, render.step: 0.5, image.supersample: 2}
scenes:
  water_asteroid:
    file: configs/scenes/water_asteroid.yaml
    ranges:
      v02: {mode: fixed, range: [0.0, 1.0]}
      v03: {mode: fixed, range: [0.0, 1.0]}
    keyframes:
      interpolation: smoothstep
      keys:
        - timestep: 0
          set: {camera.azimuth: 15}
        - timestep: 49978
          set: {camera.azimuth: 55}
  temperature:
    file: configs/scenes/temperature_mip.yaml
    ranges:
      tev: {mode: global, percentiles: [0.5, 99.9]}
  pressure:
    file: configs/scenes/pressure.yaml
    set: {shading.model: phong}
    ranges:
      prs: {mode: global, percentiles: [1, 99.9]}
animate: {enabled: true, formats: [mp4, gif], fps: 12, crf: 18}
contact_sheet: {enabled: true, columns: 8, tile_width: 256}
resources: {mem_factor: 2.0, mem_min_mb: 2000, runtime_min: 60}
