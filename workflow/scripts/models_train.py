from visrssi.core.logs import to_log_file
from visrssi.models import run
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.job import ModelJob

with to_log_file(snakemake.log[0]):
    run.main(
        job=ModelJob.from_selected(snakemake.params.settings, snakemake.wildcards),
        dataset={key: snakemake.input[key] for key in ("train", "val", "test", "norm", "site", "pretrain")
                 if key in snakemake.input.keys()},
        outputs={key: snakemake.output[key] for key in MODEL_FILES},
        threads=snakemake.threads,
        train_percent=int(snakemake.wildcards.get("percent", 100)),
    )
