# Issue 4's figure: water (v02, with a Levoy surface at v02 = 0.5), asteroid material
# (v03) and temperature (tev, black-body colours) mixed as separate media, Phong-shaded
# with a headlight. Render the unshaded twin with --set shading.model=none.
name: asteroid_shaded
fields: [v02, v03, tev]
camera: {projection: perspective, azimuth: 30, elevation: 25, distance: 2.6}
image: {width: 512, height: 512, background: [0.0, 0.0, 0.0]}
render: {mode: composite, step: 0.5, precision: float32, jitter: true, seed: 0}
shading: {model: phong, ambient: 0.1, diffuse: 0.7, specular: 0.2, shininess: 10, light: headlight}
transfer:
  v02:
    range: [0.0, 1.0]
    color: [0.10, 0.30, 0.85]
    opacity: [[0.0, 0.0], [0.1, 0.0], [1.0, 0.01]]
    levoy: [{value: 0.5, radius: 1.5, opacity: 0.6, color: [0.35, 0.55, 0.95]}]
  v03:
    range: [0.0, 1.0]
    color: [0.45, 0.22, 0.08]
    opacity: [[0.0, 0.0], [0.05, 0.0], [0.3, 0.4], [1.0, 0.8]]
  tev:
    range: [0.02, 0.7]
    colormap: "volpipe:heat"
    opacity: [[0.0, 0.0], [0.05, 0.0], [0.7, 0.3]]
