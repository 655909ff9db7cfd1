"""The report's note on the training data, the model table and the ablation, on hand-made metrics and tables."""

import json

import pandas as pd
import pytest

from visrssi.report.training_size import BEATS_KNN_FROM_WINDOWS, training_size_note


COVERED = {"val": 1.0, "test": 0.95}


def tables(train_windows: int, beats=(True, True)):
    """A model table as report_models writes it (means over seeds), and an ablation table."""
    models = pd.DataFrame({"key": ["knn", "centroid", "rnn", "per_gateway_lstm"],
                           "model": ["KNN", "Centroid", "RNN", "Per-gateway LSTMs"],
                           "mean_m": [2.68, 4.9, 4.69, 2.5], "seed_mean_m": [2.68, 4.9, 4.3, 3.10],
                           "seed_spread_m": [0.0, 0.0, 0.4, 0.12], "seeds": [1, 1, 3, 3],
                           "vs_knn": [1.0, 1.828, 1.604, 1.157], "beats_centroid_val": [True, None, *beats]})
    ablation = pd.DataFrame({"train_percent": [100, 25], "train_samples": [train_windows, train_windows // 4],
                             "seed_mean_m": [3.10, 4.20], "seed_spread_m": [0.12, 0.3]})
    return models, ablation


def test_a_small_training_set_gets_a_warning_that_says_how_much_the_networks_need():
    note = training_size_note(*tables(485), "per_gateway_lstm", COVERED)
    assert note.startswith(".. warning::") and "Too little training data" in note
    assert "485 windows" in note and f"{BEATS_KNN_FROM_WINDOWS} training windows" in note
    # The best network by the table's mean over seeds and its ratio to KNN, not the first seed's.
    assert "Per-gateway LSTMs, reached 3.10 ± 0.12 m over 3 seeds (1.16 x KNN)" in note
    assert "KNN is better still (2.68 ± 0.00 m over 1 seeds)" in note
    assert "from 4.20 ± 0.30 m with 121 windows (25 %) to 3.10 ± 0.12 m with 485" in note
    assert "val windows 100 % and of the test windows 95 %" in note
    assert "did not" not in note


def test_enough_training_data_gives_a_plain_note():
    note = training_size_note(*tables(BEATS_KNN_FROM_WINDOWS), "per_gateway_lstm", COVERED)
    assert "warning" not in note and f"trained on {BEATS_KNN_FROM_WINDOWS} windows" in note


def test_a_network_that_does_not_beat_the_centroid_on_val_is_named_in_a_warning():
    note = training_size_note(*tables(BEATS_KNN_FROM_WINDOWS, beats=(False, True)), "per_gateway_lstm", COVERED)
    assert note.startswith(".. warning::") and "Some networks did not learn" in note
    assert "RNN did not beat the centroid" in note and "Too little" not in note


def test_val_or_test_outside_trains_cells_gets_a_warning():
    note = training_size_note(*tables(BEATS_KNN_FROM_WINDOWS), "per_gateway_lstm", {"val": 0.95, "test": 0.4})
    assert note.startswith(".. warning::") and "Val or test lie where train has no data" in note
    assert "test windows 40 %" in note


def test_no_network_no_comparison():
    models, ablation = tables(485)
    assert training_size_note(models[models["key"] == "knn"], ablation, "knn", COVERED) == \
        "No network was trained in this run.\n"


def _metrics(name, test_mean, seeds=None, val_mean=1.0, percent=100, best=(4, 6, 5)):
    errors = {"mean_m": test_mean, "std_m": 1.0, "median_m": test_mean, "p90_m": 2 * test_mean, "samples": 10}
    m = {"model": name, "test": errors, "val_mean_m": val_mean, "train_percent": percent, "train_samples": percent,
         "tracked": {"val": {"mean_m": 1.0, "spread_m": 0.0}, "test": {"mean_m": 1.5, "spread_m": 0.1}}}
    if seeds:
        m["seeds"] = {"seeds": [0, 1, 2], "test_mean_m": seeds, "val_mean_m": seeds,
                      "test": {"mean_m": sum(seeds) / 3, "spread_m": 0.2}, "val": {"mean_m": val_mean, "spread_m": 0.1}}
        m["ensemble"] = {"val_mean_m": 0.9, "test": {**errors, "mean_m": 1.1}}
        m["best_epoch"], m["seed_best_epochs"] = best[0], list(best)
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
    assert "| 1.20 ± 0.20 (3) | 1.00 | – | 4, 6, 5 | 1.10 | 1.50 |" in markdown(table, MODEL_COLUMNS, "t")
    assert "| lstm | 3 | 1.000 ± 0.100 | 0.900 | 1.000 ± 0.000 | 1.200 ± 0.200 | 1.100 | 1.500 ± 0.100 |" \
        in method_comparison(metrics)


def test_the_model_table_says_which_models_beat_the_centroid_on_val_and_their_best_epochs():
    from visrssi.core import config
    from visrssi.report.settings import ModelTableSettings
    from visrssi.report.tables import MODEL_COLUMNS, markdown, model_table

    metrics = [_metrics("knn", 2.0, val_mean=1.5), _metrics("centroid", 4.0, val_mean=2.4),
               _metrics("lstm", 3.9, seeds=[3.9, 3.9, 3.9], val_mean=2.5, best=(1, 2, 1)),
               _metrics("gru", 2.5, seeds=[2.4, 2.5, 2.6], val_mean=2.3)]
    table = model_table(metrics, ModelTableSettings.from_config(config.validate({})).models).set_index("key")
    assert table.loc["knn", "beats_centroid_val"] and table.loc["gru", "beats_centroid_val"]
    assert not table.loc["lstm", "beats_centroid_val"] and pd.isna(table.loc["centroid", "beats_centroid_val"])
    assert table.loc["lstm", "best_epochs"] == "1, 2, 1" and pd.isna(table.loc["knn", "best_epochs"])
    assert table.loc["centroid", "vs_knn"] == 2.0 and pd.isna(table.loc["centroid", "window_s"])
    shown = markdown(table.reset_index(), MODEL_COLUMNS, "t")
    assert "| LSTM | 20 | 3.90 ± 0.20 (3) | 2.50 | **no** | 1, 2, 1 |" in shown


def test_the_ablation_gives_the_mean_and_spread_over_seeds_at_each_share(tmp_path):
    from visrssi.report import ablation
    from visrssi.report.settings import AblationSettings

    metrics = [_metrics("lstm", 9.0, seeds=[2.0, 2.2, 2.4], percent=100, best=(7, 9, 8)),
               _metrics("lstm", 9.0, seeds=[3.0, 3.2, 3.4], percent=25, best=(20, 25, 30))]
    paths = []
    for k, m in enumerate(metrics):
        paths.append(tmp_path / f"{k}.json")
        paths[-1].write_text(json.dumps(m))
    out = {name: tmp_path / name for name in ("a.csv", "a.md", "a.png")}
    table = ablation.main(paths, out["a.csv"], out["a.md"], out["a.png"], AblationSettings(model="lstm"))
    assert list(table["train_percent"]) == [25, 100]
    assert list(table["seed_mean_m"]) == pytest.approx([3.2, 2.2]) and list(table["seed_spread_m"]) == [0.2, 0.2]
    assert list(table["best_epochs"]) == ["20, 25, 30", "7, 9, 8"] and set(table["seeds"]) == {3}
    md = out["a.md"].read_text()
    assert "over 3 seeds" in md and "| 25 | 25 | 3.20 ± 0.20 (3) | 20, 25, 30 | 9.00 ± 1.00 |" in md
    assert out["a.png"].read_bytes()[:4] == b"\x89PNG"
