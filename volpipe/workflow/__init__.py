"""The Snakemake workflow's Python side: config loading and validation (:mod:`.config`),
job planning (:mod:`.plan`, :mod:`.rulefuncs`), range modes (:mod:`.ranges`), keyframe
interpolation (:mod:`.keyframes`), crop/downsampling (:mod:`.resample`) and the stage
functions the rules call (:mod:`.stages`). The Snakefile at the repository root and
``workflow/rules/*.smk`` only wire these together."""
