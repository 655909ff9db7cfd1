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
