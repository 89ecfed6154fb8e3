# The speed/accuracy trade at contest size (issue 16): synthetic yA31 timestep 24095 at 300^3
# over the contest bounds, 1024x1024, three scenes, against converged references, with VTK
# (fixed_point, gpu through EGL) and yt as peers. On 2 cores it runs in under an hour
# (docs/sweep.md has the measured wall time; summary.json records it):
#   snakemake -s workflow/rules/sweep.smk --configfile configs/sweeps/contest.yaml -c2
#
# The camera is orthographic for every renderer: yt is matched only through its
# plane-parallel lens (docs/sweep.md), and one camera keeps one reference per scene.
#
# The two grid blocks marked "integrator" sweep render.integration: preintegrated and
# render.step_mode: adaptive (docs/renderer.md); the table's "volpipe preintegrated" row and
# the per-mode convergence orders come from them.
name: contest
input: {kind: synthetic, run: yA31, resolution: 300, seed: 0, cache: true}
timesteps: [24095]
overrides: {}
scenes:
  # smooth: water as a faint medium, the default sweep's transfer function
  water:
    scene:
      name: contest_water
      fields: [v02]
      camera: {projection: orthographic, azimuth: 30, elevation: 25, distance: 2.8}
      image: {width: 1024, height: 1024, supersample: 1, background: [0.0, 0.0, 0.0]}
      render: {mode: composite, step: 0.5, precision: float32, early_termination: 0.99,
               jitter: false, seed: 0}
      transfer:
        v02:
          range: [0.0, 1.0]
          colormap: "volpipe:water"
          opacity: [[0.0, 0.0], [0.1, 0.0], [0.5, 0.02], [1.0, 0.05]]
  # sharp: a narrow opacity peak (half-width 0.04 in v02) at the water surface v02 = 0.5,
  # Levoy's isovalue contour in 1-D (no gradient term, so VTK and yt render the same TF);
  # opaque at its centre, so a large step steps over it
  surface:
    scene:
      name: contest_surface
      fields: [v02]
      camera: {projection: orthographic, azimuth: 30, elevation: 25, distance: 2.8}
      image: {width: 1024, height: 1024, supersample: 1, background: [0.0, 0.0, 0.0]}
      render: {mode: composite, step: 0.5, precision: float32, early_termination: 0.99,
               jitter: false, seed: 0}
      transfer:
        v02:
          range: [0.0, 1.0]
          colormap: viridis
          opacity: [[0.0, 0.0], [0.46, 0.0], [0.5, 1.0], [0.54, 0.0], [1.0, 0.0]]
  # three fields as separate media: water, asteroid material, temperature
  mix:
    scene:
      name: contest_mix
      fields: [v02, v03, tev]
      camera: {projection: orthographic, azimuth: 30, elevation: 25, distance: 2.8}
      image: {width: 1024, height: 1024, supersample: 1, background: [0.0, 0.0, 0.0]}
      render: {mode: composite, step: 0.5, precision: float32, early_termination: 0.99,
               jitter: false, seed: 0}
      transfer:
        v02:
          range: [0.0, 1.0]
          colormap: "volpipe:water"
          opacity: [[0.0, 0.0], [0.1, 0.0], [0.5, 0.02], [1.0, 0.05]]
        v03:
          range: [0.0, 1.0]
          colormap: "volpipe:asteroid"
          opacity: [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]
        tev:
          range: [0.02, 0.31]
          colormap: "volpipe:heat"
          opacity: [[0.02, 0.0], [0.05, 0.0], [0.31, 0.05]]
    # yt renders one field per source; VTK's three separate volumes take ~6 s (fixed_point)
    # and ~21 s (gpu, llvmpipe) a frame at step 1 here: one step keeps the hour
    peers: {yt: {enabled: false}, vtk: {steps: [1.0]}}
# One refinement: 1/16 voxel at 1 ray/pixel, then 1/32 at 2x2 (measured ~25 s and ~200 s a
# scene at this size); a second would take ~30 min a scene.
reference: {step: 0.0625, supersample: 1, epsilon: 0.1, max_refinements: 1}
grid:
  - {step: [2.0, 1.0, 0.5, 0.25], precision: [float32]}
  - {step: [1.0], precision: [float64]}
  - {step: [0.5], supersample: [2]}
  # integrator (see the top)
  - {step: [2.0, 1.0, 0.5, 0.25], render.integration: [preintegrated]}
  - {step: [1.0, 0.5], render.step_mode: [adaptive]}
repeats: 5
warmup: 1
threads: 2
peers:
  vtk: {enabled: true, mappers: [fixed_point, gpu], steps: [1.0, 0.5]}
  yt: {enabled: true, num_samples: [1]}
metric: delta_e2000_p95
threshold: 1.0
