# Tiny workflow config for the tests: 32^3, 2 timesteps, 2 scenes (one orbiting with two
# cameras), small images. Runs end to end in a few seconds once the kernels are cached.
name: tiny
runs:
  yA31:
    source: synth
    synth: {model: yA31, resolution: 32, timesteps: 2, seed: 0}
render:
  exr: true
  set: {image.width: 40, image.height: 32, render.step: 1.0}
scenes:
  water:
    file: configs/scenes/water_asteroid.yaml
    ranges:
      v02: {mode: fixed, range: [0.0, 1.0]}
    keyframes:
      keys:
        - {timestep: 0, set: {camera.azimuth: 10}}
        - {timestep: 49978, set: {camera.azimuth: 50}}
  pressure:
    file: configs/scenes/pressure.yaml
    set: {shading.model: phong}
    ranges:
      prs: {mode: global, percentiles: [1, 99.9]}
    orbit: {cameras: 2}
animate: {fps: 2, formats: [mp4, gif]}
contact_sheet: {columns: 2}
