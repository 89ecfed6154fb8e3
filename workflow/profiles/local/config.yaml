# Local runs (the default): snakemake --profile workflow/profiles/local --configfile configs/default.yaml
cores: 2
# A job killed midway (Ctrl-C, OOM, power cut) is re-run, never taken as done.
rerun-incomplete: true
keep-incomplete: false
printshellcmds: false
show-failed-logs: true
latency-wait: 5
