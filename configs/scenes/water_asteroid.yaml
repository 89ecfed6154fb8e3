# Water (v02) in blue and asteroid material (v03) in brown, mixed as separate media
# (extinctions add, colour is the extinction-weighted mean). Composite, perspective orbit.
name: water_asteroid
fields: [v02, v03]
camera:
  projection: perspective
  azimuth: 30          # VTK Azimuth about view_up (y is up in the contest data)
  elevation: 25
  distance: 2.8        # radii of the bounding sphere
  view_up: [0, 1, 0]
  view_angle: 30
image: {width: 512, height: 512, supersample: 1, background: [0.0, 0.0, 0.0]}
render:
  mode: composite
  step: 0.5            # voxels of the smallest spacing
  interpolation: trilinear
  precision: float32
  early_termination: 0.99
  jitter: true
  seed: 0
transfer:
  v02:
    range: [0.0, 1.0]
    colormap: "volpipe:water"     # volpipe's own sequential blues (docs/colormaps.md)
    opacity: [[0.0, 0.0], [0.1, 0.0], [0.5, 0.02], [1.0, 0.05]]
  v03:
    range: [0.0, 1.0]
    colormap: "volpipe:asteroid"  # warm grey to ochre, distinct from the water
    opacity: [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]
