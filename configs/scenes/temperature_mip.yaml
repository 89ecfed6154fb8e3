# Maximum-intensity projection of temperature (eV); the display range used in the
# contest literature is about 0.02-0.7 eV. Alpha of a MIP pixel is the TF opacity at
# the maximum (as VTK does), so the opacity is 1 over the range.
name: temperature_mip
fields: [tev]
camera: {projection: perspective, azimuth: 0, elevation: 15, distance: 2.8}
image: {width: 512, height: 512, background: [0.0, 0.0, 0.0]}
render: {mode: mip, step: 0.5, interpolation: trilinear, precision: float32}
transfer:
  tev:
    range: [0.02, 0.7]
    colormap: "volpipe:heat"
    opacity: [[0.02, 1.0], [0.7, 1.0]]
