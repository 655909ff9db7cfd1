from visrssi.core.logs import to_log_file
from visrssi.pretrain import sample
from visrssi.pretrain.settings import PretrainSampleSettings

with to_log_file(snakemake.log[0]):
    sample.main(site=snakemake.input.site, fit_path=snakemake.input.fit, map_path=snakemake.input.radio_map,
                norm=snakemake.input.norm, output=snakemake.output.windows,
                settings=PretrainSampleSettings.from_selected(snakemake.params.settings))
