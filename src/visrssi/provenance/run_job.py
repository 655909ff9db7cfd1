"""`visrssi run-job`: the command of a DVC stage, which runs exactly that stage's one Snakemake job.

It goes through Snakemake's own API, as `snakemake --force --allowed-rules RULE -- OUTPUTS` would,
so the job gets what Snakemake gives it: all of the rule's params, its threads (capped at the cores
here, as under `snakemake --cores all`), the BLAS/OpenMP thread variables set to them, its log and
benchmark. Snakemake then records the job in its metadata (.snakemake/metadata), so that after
`dvc repro` a `snakemake -n` finds it up to date, and a later change of a param, an input or a
code file reruns it under either tool.

Only the rule is allowed to run, so the DAG holds that one job: its inputs, made by earlier stages,
are read as they are, and nothing upstream is planned. Compared with the `snakemake` command line it
saves building the command line's parser, which lists every plugin's options (about a second).
Hooks (onstart, onsuccess) do not run: DVC records the stage itself.
"""

from __future__ import annotations

import sys
from pathlib import Path


def run_job(rule: str, outputs: list[str], root: Path = Path(".")) -> None:
    """Run the job of `rule` that makes `outputs`, in the project at `root`, with Snakemake."""
    from snakemake.api import SnakemakeApi
    from snakemake.settings.types import (DAGSettings, ExecutionSettings, OutputSettings,
                                          ResourceSettings)
    from snakemake.utils import available_cpu_count  # what `--cores all` gives

    root = Path(root).resolve()
    with SnakemakeApi(OutputSettings(show_failed_logs=True)) as api:
        workflow_api = api.workflow(resource_settings=ResourceSettings(cores=available_cpu_count()),
                                    snakefile=root / "Snakefile", workdir=root)
        dag_api = workflow_api.dag(DAGSettings(targets=set(outputs), forcetargets=True,
                                               allowed_rules=frozenset({rule})))
        dag_api.execute_workflow(executor="local",
                                 execution_settings=ExecutionSettings(no_hooks=True))


def register(subparsers) -> None:
    what = "run one job of the workflow with Snakemake: the command of each dvc.yaml stage"
    parser = subparsers.add_parser("run-job", help=what,
                                   description=what[0].upper() + what[1:] + " (docs/lineage.md).")
    parser.add_argument("rule", help="the Snakemake rule")
    parser.add_argument("outputs", nargs="+", help="the job's output files")
    parser.set_defaults(func=_run)


def _run(args) -> int:
    try:
        run_job(args.rule, args.outputs, Path.cwd())
    except Exception as error:  # Snakemake has printed the job's log; name the job and stop
        print(f"visrssi run-job: rule {args.rule} failed: {error}", file=sys.stderr)
        return 1
    return 0
