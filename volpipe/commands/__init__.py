"""Subcommands of the ``volpipe`` CLI, one module each (see :mod:`volpipe.cli`).

:data:`COMMANDS` lists them, so that ``volpipe --help`` and the parsing of one command
import no other command's module (their imports cost up to seconds; the test suite
checks that each module registers the name and help listed here).
"""

#: Command name → (module in this package, one-line help).
COMMANDS = {
    "animate": ("animate", "encode frames as MP4 (H.264, yuv420p) or GIF"),
    "colormap": ("colormap", "verify, design and export perceptual colormaps"),
    "compare": ("compare", "image-difference metrics (RMSE, PSNR, SSIM, CIEDE2000, FLIP) of two "
                           "images"),
    "contact-sheet": ("contact_sheet", "a labelled grid image of frames (e.g. one scene over "
                                       "time)"),
    "converge": ("converge", "converged reference render (float64, step <= 1/16 voxel, "
                             "supersampled)"),
    "convert": ("convert", "convert a timestep file into a volume store entry"),
    "figure": ("figure", "compose renders, legends and labels into a PDF/SVG/PNG figure"),
    "explore": ("explore", "interactive explorer in the browser (transfer functions, trackball, "
                           "save scene)"),
    "info": ("info", "describe a volume file or store entry (grid, fields, ranges, histograms)"),
    "reference": ("reference", "VTK render: the scene through pyvista/VTK (off-screen), for comparison"),
    "render": ("render", "render one timestep with a scene (PNG and/or EXR)"),
    "report": ("report", "write the HTML report page from a manifest of produced files"),
    "slice": ("slice", "axis- or view-aligned slice through a point, coloured by the scene's TF"),
    "stats": ("stats", "pooled per-field statistics over store entries (a run's timesteps)"),
    "sweep": ("sweep", "speed/accuracy sweeps (points, peers, reference, collect, recommend)"),
    "synth": ("synth", "write synthetic asteroid-impact timesteps (.vti, contest layout)"),
    "tf2d-histogram": ("tf2d", "2-D histogram of value vs |grad f| with the scene's 2-D TF "
                               "widgets"),
    "warmup": ("warmup", "compile the renderer's standard modes into the Numba cache"),
    "workflow": ("workflow", "the Snakemake workflow: run, check, job steps"),
}
