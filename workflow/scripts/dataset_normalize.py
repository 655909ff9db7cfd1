from visrssi.core.logs import to_log_file
from visrssi.dataset import normalize
from visrssi.dataset.contract import SPLITS

with to_log_file(snakemake.log[0]):
    normalize.main(
        inputs={name: snakemake.input[name] for name in SPLITS},
        outputs={name: snakemake.output[name] for name in SPLITS},
        norm_path=snakemake.output.norm,
    )
