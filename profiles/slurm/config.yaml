# Snakemake profile for a SLURM cluster (docs/scaling.md), through Snakemake's SLURM executor with
# a submission's jobs run side by side inside it (executor/, the `slurm-groups` executor):
#   pip install ./profiles/slurm/executor   # into the project's venv, on the login node
#   snakemake --profile profiles/slurm
# Each job becomes one sbatch submission sized from its rule's `threads` (cpus per task),
# `resources.mem_mb` and `resources.runtime` (minutes). Snakemake itself stays on the login node
# and needs the project folder on a file system the compute nodes share.
executor: slurm-groups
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
# Short jobs go to the cluster in Snakemake job groups, one submission for several jobs: a SLURM job
# costs seconds to start (on a busy cluster, minutes in the queue) before its own work, which for
# these jobs is seconds. One Snakemake inside the submission runs a group's jobs, side by side up to
# the CPUs it asks for: the summed threads of the jobs that could run at once. A session's jobs form
# two groups, because the SfM jobs (features, match, map) lie between them: the jobs before SfM, and
# those from the alignment on. The cross-session jobs form two more, the dataset before training and
# the reports after it. SfM, training, drift, the filter report (these grow with the site) and the
# dataset card stay their own submissions, so they run side by side with the groups.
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
  - split=site_dataset
  - normalize=site_dataset
  - export=site_dataset
  - dataset_plots=site_dataset
  - coverage=site_dataset
  - report_models=site_reports
  - report_ablation=site_reports
  - report_training_size=site_reports
  - survey=site_reports
# Several sessions can share a submission, which then asks for the summed threads of their jobs,
# up to `cores` (which also caps every rule's threads): with nodes of 32 cores, for example,
#   group-components: [session_raw=32, session_labels=32]
#   cores: 32
# benchmarks/many_sessions.py measures it on one node: all sessions in one submission, cores the node's.
