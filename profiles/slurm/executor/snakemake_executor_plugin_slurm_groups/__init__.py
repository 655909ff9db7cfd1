"""Snakemake's SLURM executor (snakemake-executor-plugin-slurm) with two changes, for many short jobs:
`snakemake --executor slurm-groups` (profiles/slurm).

- A submission's jobs are run by the Snakemake that the submission starts, as a local run runs
  them: side by side up to the CPUs the submission asked for. The plugin runs them one after
  another, each as a job step that starts Snakemake and parses the Snakefile again
  (https://github.com/snakemake/snakemake-executor-plugin-slurm/issues/469), seconds a job.
- The status poll, which the plugin makes 10 s longer after every poll that saw no job end, up to
  180 s, is capped at --slurm-groups-max-seconds-between-status-checks.

Everything else (submission, resources, accounts, status, cancelling) is the plugin's.
"""

from dataclasses import dataclass, field

from snakemake_executor_plugin_slurm import Executor as SlurmExecutor
from snakemake_executor_plugin_slurm import ExecutorSettings as SlurmExecutorSettings
from snakemake_executor_plugin_slurm import common_settings

__all__ = ["Executor", "ExecutorSettings", "common_settings"]


@dataclass
class ExecutorSettings(SlurmExecutorSettings):
    max_seconds_between_status_checks: int = field(
        default=180,
        metadata={
            "help": "The longest wait between two status polls (the plugin's own cap is 180 s).",
            "env_var": False,
            "required": False,
        },
    )


class Executor(SlurmExecutor):
    def additional_general_args(self):
        # the plugin's are `--executor slurm-jobstep --jobs 1`: a job step, and a Snakemake start,
        # for each job, one after another; inside the allocation the local executor runs them
        return "--executor local"

    def get_job_args(self, job):
        # the submission's CPUs, which the plugin asks SLURM for: the job's (a group's: its summed)
        # threads, not the run's --cores that the arguments hold before (the last one counts)
        return f"{super().get_job_args(job)} --cores {job.threads}"

    async def check_active_jobs(self, active_jobs):
        async for still_running in super().check_active_jobs(active_jobs):
            yield still_running
        self.next_seconds_between_status_checks = min(
            self.next_seconds_between_status_checks,
            self.workflow.executor_settings.max_seconds_between_status_checks,
        )
