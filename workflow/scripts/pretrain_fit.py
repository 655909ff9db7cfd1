from visrssi.core.logs import to_log_file
from visrssi.pretrain import radio_fit
from visrssi.pretrain.settings import PretrainFitSettings

with to_log_file(snakemake.log[0]):
    radio_fit.main(train=snakemake.input.train, site=snakemake.input.site, fit_path=snakemake.output.fit,
                   map_path=snakemake.output.radio_map,
                   settings=PretrainFitSettings.from_selected(snakemake.params.settings))
