# SLURM clusters (snakemake-executor-plugin-slurm):
#   snakemake --profile workflow/profiles/slurm --configfile configs/contest.yaml
# Each job is one sbatch submission. Memory (mem_mb) and threads come from the rules
# (estimated from the volume and image sizes, see volpipe/workflow/plan.py); runtime and
# partition/account defaults below. Set your account/partition here or with
# --default-resources slurm_account=... slurm_partition=... on the command line.
executor: slurm
jobs: 200
latency-wait: 60
rerun-incomplete: true
keep-going: true
retries: 1
max-jobs-per-second: 5
printshellcmds: true
show-failed-logs: true
default-resources:
  runtime: 30
  mem_mb: 2000
  cpus_per_task: 1
  # slurm_account: "myaccount"
  # slurm_partition: "standard"
set-threads:
  render: 4
  render_orbit: 4
set-resources:
  render:
    cpus_per_task: 4
    runtime: 60
  render_orbit:
    cpus_per_task: 4
    runtime: 60
  stats:
    runtime: 60
  animate:
    mem_mb: 4000
  contact_sheet:
    mem_mb: 4000
# Opt-in batching (docs/workflow.md, "One job per scene, measured against batching"): submit
# K render jobs per sbatch job, so one submission and one Snakemake start serve K frames.
# A group asks Slurm for the sum of its members' CPUs and memory: keep K x cpus_per_task
# (4 above) within the CPUs of one node. Add to the snakemake command line, e.g. for K = 3:
#   --groups render=frames render_orbit=frames --group-components frames=3
