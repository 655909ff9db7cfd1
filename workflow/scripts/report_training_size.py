from visrssi.core.logs import to_log_file
from visrssi.report import training_size
from visrssi.report.settings import AblationSettings

with to_log_file(snakemake.log[0]):
    training_size.main(models_csv=snakemake.input.models, ablation_csv=snakemake.input.ablation,
                       split_json=snakemake.input.split,
                       settings=AblationSettings.from_selected(snakemake.params.settings), out=snakemake.output.note)
