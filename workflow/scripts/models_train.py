from visrssi.core.logs import to_log_file
from visrssi.models import run
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.evaluate import EvaluateSettings
from visrssi.models.folder import inputs_from_rule
from visrssi.models.settings import SETTINGS_CLASSES, TrainSettings, model_section
from visrssi.models.tracking import TrackSettings

with to_log_file(snakemake.log[0]):
    settings = snakemake.params.settings
    name = snakemake.wildcards.get("model") or settings["evaluate.ablation_model"]
    run.main(
        name=name,
        settings=SETTINGS_CLASSES[name].from_selected(settings, section=model_section(name)),
        training=TrainSettings.from_selected(settings),
        evaluation=EvaluateSettings.from_selected(settings),
        track_settings=TrackSettings.from_selected(settings),
        dataset={key: snakemake.input[key] for key in ("train", "val", "test", "norm", "site")},
        outputs={key: snakemake.output[key] for key in MODEL_FILES},
        threads=snakemake.threads,
        train_percent=int(snakemake.wildcards.get("percent", 100)),
        input_settings=inputs_from_rule(settings),
    )
