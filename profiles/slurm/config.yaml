# Snakemake profile for a SLURM cluster (docs/scaling.md), through Snakemake's SLURM executor:
#   pip install snakemake-executor-plugin-slurm   # into the project's venv, on the login node
#   snakemake --profile profiles/slurm
# Each job becomes one sbatch submission sized from its rule's `threads` (cpus per task),
# `resources.mem_mb` and `resources.runtime` (minutes). Snakemake itself stays on the login node
# and needs the project folder on a file system the compute nodes share.
executor: slurm
jobs: 100                 # at most this many jobs queued or running at once
latency-wait: 60          # seconds to wait for outputs to appear on the shared file system
retries: 1
rerun-incomplete: true
show-failed-logs: true
default-resources:
  slurm_account: "<your account>"     # replace, or drop when your cluster has a default
  slurm_partition: "<your partition>"
# A rule that needs more on your cluster, e.g. SfM on long sessions:
# set-resources:
#   map:
#     mem_mb: 16000
#     runtime: 240
