# Throughput at the contest's scale on synthetic data (docs/workflow.md, "Contest scale"):
# two runs of 24 timesteps each at 300^3 over the contest's bounds (the synthetic generator
# always spans them), float32 like the contest's files, and the three default scenes at
# 1024^2 with the contest settings (step 0.5 voxel). 144 frames, no VTK comparisons (their
# cost is VTK's, not volpipe's). Measure with
#   /usr/bin/time -v snakemake --profile workflow/profiles/local --configfile configs/contest-scale.yaml
# or run it on a cluster with --profile workflow/profiles/slurm.
name: contest-scale
runs:
  yA31:
    source: synth
    synth: {model: yA31, resolution: 300, timesteps: 24, seed: 0}
  yB31:
    source: synth
    synth: {model: yB31, resolution: 300, timesteps: 24, seed: 0}
render:
  exr: true
  threads: 2
  set: {image.width: 1024, image.height: 1024, render.step: 0.5}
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
animate: {enabled: true, formats: [mp4], fps: 12, crf: 18}
contact_sheet: {enabled: true, columns: 6, tile_width: 256}
compare: {enabled: false}
report: {enabled: true, embed: false, sweeps: false}
resources: {mem_factor: 2.0, mem_min_mb: 2000, runtime_min: 60}
