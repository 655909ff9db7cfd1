"""Unit tests of the localisation models: windows, shapes, overfitting, fusion, KNN, geometry."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import torch
from torch import nn

from visrssi.core import config
from visrssi.models import fused_lstm, nets, separate_lstms
from visrssi.models.families import NEURAL, settings_from_config
from visrssi.models.neighbours import KNNRegressor
from visrssi.models.sequences import Windows, build_windows, segment_share
from visrssi.models.settings import TrainSettings
from visrssi.models.train import Localiser, Stopping, fit, make_deterministic, predict
from visrssi.models.trilateration import GeometricLocaliser
from visrssi.testing.models_toy import GATEWAYS, rssi_dbm, walk
from visrssi.testing.project import defaults

DEFAULTS = config.validate({})


def segment_table(lengths):
    """Rows whose every RSSI column holds the row number, in segments of the given lengths."""
    rows = []
    for segment, length in enumerate(lengths):
        for i in range(length):
            rows.append({"session": "s01", "beacon": "B", "t": (segment * 1000 + i) * 10**9,
                         "segment": segment, "x": float(len(rows)), "y": 0.0})
    table = pd.DataFrame(rows)
    for g in range(3):
        table[f"rssi_gw{g + 1}"] = np.arange(len(table), dtype=np.float32)
    return table


def test_windows_end_at_their_row_and_stay_inside_the_segment():
    table = segment_table([5, 3])
    windows = build_windows(table.sample(frac=1, random_state=0), window_s=4)
    assert windows.features.shape == (8, 4, 3)
    history = windows.features[:, :, 0]
    # Each window ends at its own row, and its label is that row's.
    np.testing.assert_array_equal(history[:, -1], windows.labels[:, 0])
    # Row 5 starts segment 1: its history repeats row 5, never rows 0-4 of segment 0.
    np.testing.assert_array_equal(history[5], [5, 5, 5, 5])
    np.testing.assert_array_equal(history[7], [5, 5, 6, 7])
    np.testing.assert_array_equal(history[4], [1, 2, 3, 4])


def test_windows_refuse_nan():
    table = segment_table([3])
    table.loc[1, "rssi_gw2"] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        build_windows(table, window_s=2)


def test_ablation_shares_are_nested_whole_segments_drawn_over_the_walk():
    table = segment_table([7] * 15).sample(frac=1, random_state=1)  # 105 rows; x is the row number
    shares = {p: segment_share(table, p, seed=0) for p in (25, 50, 75, 99)}
    for smaller, larger in zip((25, 50, 75), (50, 75, 99)):
        share = shares[smaller]
        assert len(share) == round(105 * smaller / 100)
        assert set(share["x"]) < set(shares[larger]["x"])  # nested
        sizes = share.groupby("segment").size()
        assert (sizes == 7).sum() == len(sizes) - 1  # whole segments, the last one drawn cut short
        assert (share.groupby("segment")["x"].min() % 7 == 0).all()  # from its start: windows keep history
    # Over the walk: a prefix in time would be segments 0-3.
    assert shares[25]["segment"].max() > 3
    assert segment_share(table, 25, seed=0).equals(shares[25])
    assert set(segment_share(table, 25, seed=1)["segment"]) != set(shares[25]["segment"])


@pytest.mark.parametrize("name", NEURAL)
def test_each_network_maps_windows_to_positions(name):
    torch.manual_seed(0)
    net = nets.build_net(name, settings_from_config(name, DEFAULTS), steps=7, gateways=5)
    assert net(torch.randn(4, 7, 5)).shape == (4, 2)


@pytest.mark.parametrize("name", NEURAL)
def test_each_network_overfits_a_tiny_batch(name):
    make_deterministic(0, 1)
    settings = settings_from_config(name, DEFAULTS)
    if name == "transformer":
        settings = replace(settings, dropout=0.0)
    net = nets.build_net(name, settings, steps=6, gateways=5)
    windows, targets = torch.randn(8, 6, 5), torch.randn(8, 2)
    optimiser = torch.optim.Adam(net.parameters(), lr=3e-3)
    initial = nn.functional.mse_loss(net(windows), targets).item()
    for _ in range(300):
        loss = nn.functional.mse_loss(net(windows), targets)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
    assert loss.item() < 0.02 * initial


def test_fused_lstms_equal_separate_nn_lstms():
    torch.manual_seed(0)
    separate = [nn.LSTM(1, 16, batch_first=True) for _ in range(5)]
    fused = fused_lstm.FusedLSTMs(5, 16)
    fused.load_separate(separate)
    window = torch.randn(3, 9, 5, requires_grad=True)
    expected = torch.stack([lstm(window[:, :, g : g + 1])[1][0][-1] for g, lstm in enumerate(separate)])
    got = fused(window)
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-6)
    with torch.no_grad():  # the inference path keeps one step only
        torch.testing.assert_close(fused(window), expected, rtol=1e-5, atol=1e-6)
    # Gradients agree too, for the input and for every weight of every group.
    weight = torch.randn_like(expected)
    separate_params = [getattr(lstm, f"{name}_l0") for name in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")
                       for lstm in separate]
    expected_grads = torch.autograd.grad((expected * weight).sum(), [window, *separate_params])
    got_grads = torch.autograd.grad((got * weight).sum(), [window, fused.weight_ih, fused.weight_hh,
                                                           fused.bias_ih, fused.bias_hh])
    torch.testing.assert_close(got_grads[0], expected_grads[0], rtol=1e-5, atol=1e-6)
    for got_grad, group_grads in zip(got_grads[1:], (expected_grads[1 + 5 * k : 6 + 5 * k] for k in range(4))):
        torch.testing.assert_close(got_grad, torch.stack(group_grads), rtol=1e-5, atol=1e-6)


def test_fused_lstms_backward_passes_gradcheck():
    torch.manual_seed(0)
    fused = fused_lstm.FusedLSTMs(3, 4).double()
    names, params = zip(*fused.named_parameters())

    def final_states(window, *weights):
        return torch.func.functional_call(fused, dict(zip(names, weights)), (window,))

    window = torch.randn(2, 5, 3, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(final_states, (window, *params))


def test_per_gateway_model_equals_its_unfused_reference():
    torch.manual_seed(1)
    unfused = separate_lstms.SeparatePerGatewayLSTM(5, 8, fc_layers=4, fc_hidden=12)
    fused = nets.PerGatewayLSTM(5, 8, fc_layers=4, fc_hidden=12)
    fused.lstms.load_separate(list(unfused.lstms))
    fused.head.load_state_dict(unfused.head.state_dict())
    window, targets = torch.randn(6, 20, 5), torch.randn(6, 2)
    for model in (unfused, fused):
        prediction = model(window)
        nn.functional.smooth_l1_loss(prediction, targets).backward()
    torch.testing.assert_close(prediction, unfused(window), rtol=1e-5, atol=1e-6)
    # The training step sees the same gradients: the head's, and the LSTMs' stacked per gateway.
    for name, param in fused.head.named_parameters():
        torch.testing.assert_close(param.grad, unfused.head.get_parameter(name).grad, rtol=1e-5, atol=1e-6)
    for name, param in fused.lstms.named_parameters():
        expected = torch.stack([getattr(lstm, f"{name}_l0").grad for lstm in unfused.lstms])
        torch.testing.assert_close(param.grad, expected, rtol=1e-5, atol=1e-6)


def brute_force_knn(train_x, train_y, queries, k):
    distances = np.linalg.norm(queries[:, None, :] - train_x[None], axis=2)
    nearest = np.argsort(distances, axis=1, kind="stable")[:, :k]
    return train_y[nearest].mean(axis=1)


def test_knn_matches_brute_force_and_chooses_the_best_k():
    rng = np.random.default_rng(0)
    train_x, train_y = rng.normal(size=(200, 5)), rng.uniform(0, 10, size=(200, 2))
    val_x, val_y = rng.normal(size=(50, 5)), rng.uniform(0, 10, size=(50, 2))
    knn = KNNRegressor(train_x, train_y, k=7)
    np.testing.assert_allclose(knn.predict(val_x), brute_force_knn(train_x, train_y, val_x, 7), rtol=1e-5)
    errors = knn.choose_k(val_x, val_y, [1, 3, 10, 40])
    brute = {k: np.linalg.norm(brute_force_knn(train_x, train_y, val_x, k) - val_y, axis=1).mean()
             for k in [1, 3, 10, 40]}
    assert errors == pytest.approx(brute)
    assert knn.k == min(brute, key=brute.get)


def test_knn_distance_weighting_favours_the_nearest():
    knn = KNNRegressor(np.array([[0.0], [1.0], [10.0]]), np.array([[0.0, 0], [1, 0], [10, 0]]), k=3,
                       weights="distance")
    prediction = knn.predict(np.array([[0.1]]))[0, 0]
    assert 0.0 < prediction < 1.0


def test_geometric_least_squares_is_exact_on_noise_free_ranges():
    rng = np.random.default_rng(0)
    truth = walk(rng, 50)
    localiser = GeometricLocaliser(GATEWAYS, -59.0, 2.0, beacon_height_m=1.0, method="least_squares")
    predicted = localiser.predict(rssi_dbm(rng, truth, noise_db=0.0))
    np.testing.assert_allclose(predicted, truth, atol=1e-3)
    centroid = GeometricLocaliser(GATEWAYS, -59.0, 2.0, 1.0, method="weighted_centroid").predict(
        rssi_dbm(rng, truth, noise_db=0.0))
    assert np.linalg.norm(centroid - truth, axis=1).mean() > 0.1  # a cruder estimate, still in the room
    assert ((centroid >= 0) & (centroid <= [16, 10])).all()


def small_windows(seed, samples=64):
    rng = np.random.default_rng(seed)
    features = rng.normal(size=(samples, 4, 5)).astype(np.float32)
    labels = (features[:, -1, :2] * 2 + 5).astype(np.float32)
    return Windows(features, labels, pd.DataFrame({"row": range(samples)}))


def train_small(seed=0, patience=50):
    make_deterministic(seed, 1)
    train, val = small_windows(1), small_windows(2, 32)
    mlp = settings_from_config("mlp", DEFAULTS)
    localiser = Localiser(nets.build_net("mlp", mlp, 4, 5),
                          train.labels.mean(0), train.labels.std(0))
    settings = defaults(TrainSettings, seed=seed, max_epochs=15, time_budget_s=600, batch_size=16,
                        lr_halve_every=100, patience=patience, val_smoothing=0.6)
    return localiser, fit(localiser, train, val, settings, mlp, step_s=1.0), val


def test_training_is_deterministic_and_keeps_the_best_epoch():
    first, result, val = train_small()
    second, again, _ = train_small()
    assert result.history == again.history
    for a, b in zip(first.state_dict().values(), second.state_dict().values()):
        assert torch.equal(a, b)
    restored = np.linalg.norm(predict(first, val) - val.labels, axis=1).mean()
    assert restored == pytest.approx(result.best_val_error_m, rel=1e-6)
    # The kept epoch is the smoothed val error's minimum, and its own val error is the one reported.
    kept = min(result.history, key=lambda h: h["val_smoothed_m"])
    assert result.best_epoch == kept["epoch"]
    assert result.best_val_error_m == pytest.approx(kept["val_mean_m"], abs=1e-4)
    _, other_seed, _ = train_small(seed=1)
    assert other_seed.history != result.history


def test_stopping_keeps_an_epoch_whose_neighbours_score_low_not_one_lucky_epoch():
    # A small val: epoch 2 scores low by chance between two poor epochs; epochs 5-8 are low together.
    curve = [3.0, 1.6, 2.9, 2.2, 1.8, 1.7, 1.75, 1.8, 1.9, 2.0, 2.1, 2.2]

    def kept(smoothing, patience=8):
        stopping = Stopping(patience, smoothing)
        for epoch, error in enumerate(curve, start=1):
            stopping.update(epoch, error)
            if stopping.exhausted(epoch):
                return stopping.best_epoch, epoch
        return stopping.best_epoch, len(curve)

    assert kept(0.0) == (2, 10)  # the epoch's own error: the lucky epoch, stopped 8 epochs after it
    best, stopped = kept(0.6)
    assert 5 <= best <= 8 and stopped == len(curve)
    assert kept(0.6, patience=3) == (best, best + 3)


def test_training_stops_after_patience_epochs_without_progress():
    _, result, _ = train_small(patience=1)
    assert result.stopped_by in ("patience", "max_epochs")
    if result.stopped_by == "patience":
        assert result.epochs == result.best_epoch + 1
