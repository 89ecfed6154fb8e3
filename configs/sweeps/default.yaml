# The default speed/accuracy sweep: water (v02) of a synthetic yA31 timestep at 64^3,
# composite with a colormap, 128x128, against a converged reference; VTK and yt as peers.
#   snakemake -s workflow/rules/sweep.smk --configfile configs/sweeps/default.yaml -c2
# One field on purpose: VTK renders several fields as separate volumes and yt one field
# per source, so a single-field scene is the one all three can render alike.
name: default
scene:
  name: sweep_water
  fields: [v02]
  camera: {projection: perspective, azimuth: 30, elevation: 25, distance: 2.8}
  image: {width: 128, height: 128, supersample: 1, background: [0.0, 0.0, 0.0]}
  render: {mode: composite, step: 0.5, precision: float32, early_termination: 0.99,
           jitter: false, seed: 0}
  transfer:
    v02:
      range: [0.0, 1.0]
      colormap: viridis
      opacity: [[0.0, 0.0], [0.1, 0.0], [0.5, 0.05], [1.0, 0.1]]
input: {kind: synthetic, run: yA31, resolution: 64, seed: 0}
timesteps: [24095]
reference: {step: 0.0625, supersample: 2, epsilon: 0.1, max_refinements: 2}   # measured: 3 levels, ~100 s
grid:
  - {step: [2.0, 1.0, 0.5, 0.25, 0.125], precision: [float32, float64]}
  - {step: [1.0, 0.5, 0.25], supersample: [2]}
  - {interpolation: [nearest]}
  - {early_termination: [0.95]}
  - {jitter: [true]}
  - {empty_space_skipping: [false]}
  - {image_size: [32, 64]}
repeats: 5
warmup: 1
threads: 2
peers:
  vtk: {enabled: true, mappers: [fixed_point, gpu], steps: [1.0, 0.5, 0.25]}
  yt: {enabled: true, num_samples: [1, 4]}
metric: delta_e2000_p95
threshold: 1.0
