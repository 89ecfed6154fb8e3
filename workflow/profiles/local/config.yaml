# Local runs (the default): snakemake --profile workflow/profiles/local --configfile configs/default.yaml
cores: 2
# A job killed midway (Ctrl-C, OOM, power cut) is re-run, never taken as done.
rerun-incomplete: true
keep-incomplete: false
printshellcmds: false
show-failed-logs: true
latency-wait: 5
# Snakemake's default ILP scheduler solves a MILP (CBC, a subprocess) every time a job ends:
# on 2 cores that took 15 s of the default config's 134 s (greedy: 119 s, one run each,
# `bash scripts/run.sh` vs `bash scripts/run.sh --scheduler greedy`). The workflow has no
# temp files or priorities for the ILP to weigh.
scheduler: greedy
