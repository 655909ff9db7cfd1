"""The report's note on the training-set size, on hand-made model and ablation tables."""

import pandas as pd

from visrssi.report.training_size import BEATS_KNN_FROM_WINDOWS, training_size_note


def tables(train_windows: int):
    models = pd.DataFrame({"key": ["knn", "rnn", "per_gateway_lstm"], "model": ["KNN", "RNN", "Per-gateway LSTMs"],
                           "mean_m": [2.68, 4.69, 3.10]})
    ablation = pd.DataFrame({"train_percent": [100, 25], "train_samples": [train_windows, train_windows // 4],
                             "mean_m": [3.10, 4.20]})
    return models, ablation


def test_a_small_training_set_gets_a_warning_that_says_how_much_the_networks_need():
    note = training_size_note(*tables(485), "per_gateway_lstm")
    assert note.startswith(".. warning::")
    assert "485 windows" in note and f"{BEATS_KNN_FROM_WINDOWS} training windows" in note
    # The best network, its ratio to KNN, and this run's ablation from its smallest share.
    assert "Per-gateway LSTMs, reached 3.10 m and 1.16 x KNN (2.68 m)" in note
    assert "from 4.20 m with 121 windows (25 %) to 3.10 m with 485" in note


def test_enough_training_data_gives_a_plain_note():
    note = training_size_note(*tables(BEATS_KNN_FROM_WINDOWS), "per_gateway_lstm")
    assert "warning" not in note and f"trained on {BEATS_KNN_FROM_WINDOWS} windows" in note


def test_no_network_no_comparison():
    models, ablation = tables(485)
    assert training_size_note(models[models["key"] == "knn"], ablation, "knn") == "No network was trained in this run.\n"


def _metrics(name, test_mean, seeds=None):
    errors = {"mean_m": test_mean, "std_m": 1.0, "median_m": test_mean, "p90_m": 2 * test_mean, "samples": 10}
    m = {"model": name, "test": errors, "val_mean_m": test_mean,
         "tracked": {"val": {"mean_m": 1.0, "spread_m": 0.0}, "test": {"mean_m": 1.5, "spread_m": 0.1}}}
    if seeds:
        m["seeds"] = {"seeds": [0, 1, 2], "test_mean_m": seeds, "val_mean_m": seeds,
                      "test": {"mean_m": sum(seeds) / 3, "spread_m": 0.2}, "val": {"mean_m": 1.0, "spread_m": 0.1}}
        m["ensemble"] = {"val_mean_m": 0.9, "test": {**errors, "mean_m": 1.1}}
    return m


def test_the_model_table_ranks_by_the_mean_over_seeds_and_shows_the_spread_and_ensemble():
    from visrssi.core import config
    from visrssi.report.tables import MODEL_COLUMNS, markdown, method_comparison, model_table
    from visrssi.report.settings import ModelTableSettings

    metrics = [_metrics("knn", 2.0), _metrics("lstm", 1.0, seeds=[1.0, 1.2, 1.4])]
    settings = ModelTableSettings.from_config(config.validate({"models": {"lstm": {"window_s": 30}}}))
    table = model_table(metrics, settings.models)
    lstm = table.set_index("key").loc["lstm"]
    assert lstm["window_s"] == 30 and table.set_index("key").loc["knn"]["window_s"] == 1
    assert lstm["seed_mean_m"] == 1.2 and lstm["seed_spread_m"] == 0.2 and lstm["seeds"] == 3
    assert lstm["vs_knn"] == 0.6 and lstm["ensemble_mean_m"] == 1.1 and lstm["tracked_mean_m"] == 1.5
    knn = table.set_index("key").loc["knn"]
    assert knn["seed_mean_m"] == 2.0 and knn["seed_spread_m"] == 0 and pd.isna(knn["ensemble_mean_m"])
    assert "| 1.20 ± 0.20 (3) | 1.10 | 1.50 |" in markdown(table, MODEL_COLUMNS, "t")
    assert "| lstm | 3 | 1.000 ± 0.100 | 0.900 | 1.000 ± 0.000 | 1.200 ± 0.200 | 1.100 | 1.500 ± 0.100 |" \
        in method_comparison(metrics)
