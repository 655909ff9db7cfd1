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
# A session's short jobs go to the cluster as one submission each, not one per job (Snakemake job
# groups; a group runs one job after another on one node). Two groups, because the SfM jobs (features,
# match, map), which stay their own submissions, lie between them: the jobs before SfM, and those from
# the alignment on. Training and the cross-session jobs stay their own too.
groups:
  - twin_session=session_raw
  - parse=session_raw
  - filter=session_raw
  - keyframes=session_raw
  - align=session_labels
  - poses=session_labels
  - audit=session_labels
  - window=session_labels
  - interpolate=session_labels
  - report_audit=session_labels
  - report_trajectory=session_labels
