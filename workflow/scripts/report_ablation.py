from visrssi.logs import to_log_file
from visrssi.report.plots import ablation_figure
from visrssi.report.tables import write_ablation_table

with to_log_file(snakemake.log[0]):
    model = snakemake.params.settings["evaluate.ablation_model"]
    table = write_ablation_table(snakemake.input.metrics, model, snakemake.output.csv, snakemake.output.md)
    print(table.to_string(index=False))
    ablation_figure(table, model, snakemake.output.plot)
