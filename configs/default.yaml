# The built-in default study (the README's main command): two synthetic ensemble members at
# 128^3 with 8 timesteps each - yA31 (direct impact) and yB31 (airburst at 5 km) - and three
# scenes: water + asteroid (multi-field composite), temperature (MIP) and pressure (shaded
# composite on a log10 scale). Outputs: reports/default/<scene>/<run>/ (frames, MP4, GIF, contact sheet,
# VTK comparisons) and the report reports/default/index.html.
name: default
data_dir: data
reports_dir: reports
logs_dir: logs
runs:
  yA31:
    source: synth
    synth: {model: yA31, resolution: 128, timesteps: 8, seed: 0}
  yB31:
    source: synth
    synth: {model: yB31, resolution: 128, timesteps: 8, seed: 0}
render:
  exr: true
  threads: 1
  # Image size and step chosen so the whole study finishes on 2 cores in a few minutes
  # (measured in docs/workflow.md); raise them for figures.
  set: {image.width: 320, image.height: 320, render.step: 0.75}
scenes:
  water_asteroid:
    file: configs/scenes/water_asteroid.yaml
    ranges:
      v02: {mode: fixed, range: [0.0, 1.0]}
      v03: {mode: fixed, range: [0.0, 1.0]}
    # The camera swings round while the impact unfolds; the asteroid's opacity rises as it
    # spreads thin, so late frames still show it.
    keyframes:
      interpolation: smoothstep
      keys:
        - timestep: 0
          set: {camera.azimuth: 15, transfer.v03.opacity: [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]}
        - timestep: 49978
          set: {camera.azimuth: 55, transfer.v03.opacity: [[0.0, 0.0], [0.02, 0.0], [0.2, 0.6], [1.0, 0.9]]}
  temperature:
    file: configs/scenes/temperature_mip.yaml
    ranges:
      # Stable colours over the animation: the run's pooled 0.5-99.9th percentiles.
      tev: {mode: global, percentiles: [0.5, 99.9]}
  pressure:
    file: configs/scenes/pressure.yaml
    # Phong-shaded by the pressure gradient: the shock front reads as a surface.
    set: {shading.model: phong}
    ranges:
      prs: {mode: global, percentiles: [1, 99.9]}
animate: {enabled: true, formats: [mp4, gif], fps: 4, crf: 18, label: "{run}  t = {timestep:05d}",
          legend: true}
contact_sheet: {enabled: true, columns: 4, tile_width: 0, label: "t = {timestep:05d}", legend: true}
# A figure per scene and run for papers: 4 timesteps in a row, labelled, with a scale bar and
# the legends (colour under the opacity curve, over the histogram), 180 mm wide; PDF + PNG.
figure: {enabled: true, timesteps: {count: 4}, formats: [pdf, png], width_mm: 180, dpi: 200,
         annotations: {label: true, scale_bar: true, box: false}}
# The same frames through pyvista/VTK for the report's side-by-side comparisons: the middle
# timestep of each run and scene, with both VTK mappers (12 reference + 12 compare jobs).
compare: {enabled: true, timesteps: middle, mappers: [gpu, fixed_point], repeats: 3}
# One self-contained page: reports/default/index.html (with the sweeps under reports/sweeps/).
report: {enabled: true, embed: false, sweeps: true}
