from visrssi.core.logs import to_log_file
from visrssi.report.plots import ablation_figure
from visrssi.report.tables import AblationSettings, write_ablation_table

with to_log_file(snakemake.log[0]):
    settings = AblationSettings.from_selected(snakemake.params.settings)
    table = write_ablation_table(
        metrics_paths=snakemake.input.metrics,
        settings=settings,
        csv_path=snakemake.output.csv,
        md_path=snakemake.output.md,
    )
    print(table.to_string(index=False))
    ablation_figure(table=table, model=settings.model, out=snakemake.output.plot)
