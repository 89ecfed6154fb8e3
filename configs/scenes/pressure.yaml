# Pressure (ubar) on a log10 scale: ~3.4e4 (thin air at 23 km) to ~1.3e9 (deep ocean
# and shock). Gaussian opacity bumps with widths in decades pick out the shock front.
name: pressure
fields: [prs]
camera: {projection: perspective, azimuth: -35, elevation: 20, distance: 2.8}
image: {width: 512, height: 512, background: [0.0, 0.0, 0.0]}
render: {mode: composite, step: 0.5, precision: float32, jitter: true, seed: 1}
transfer:
  prs:
    range: [3.4e4, 1.3e9]
    scale: log10
    colormap: "volpipe:pressure"
    primitives:
      - {type: gaussian, center: 1.0e6, width: 0.25, height: 0.02}
      - {type: ramp, start: 1.0e8, end: 1.3e9, height: 0.05}
