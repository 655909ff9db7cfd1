from visrssi.core.logs import to_log_file
from visrssi.report.tables import AblationSettings
from visrssi.report.training_size import write_training_size_note

with to_log_file(snakemake.log[0]):
    note = write_training_size_note(
        models_csv=snakemake.input.models,
        ablation_csv=snakemake.input.ablation,
        settings=AblationSettings.from_selected(snakemake.params.settings),
        out=snakemake.output.note,
    )
    print(note)
