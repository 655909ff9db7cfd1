"""ONNX export: each network with its normalisation gives torch's positions in onnxruntime."""

import numpy as np
import onnx
import onnxruntime
import pandas as pd
import pytest

from visrssi.core import config
from visrssi.dataset import normalize
from visrssi.locate.export import INPUT, export_onnx
from visrssi.locate.model import LocatingModel
from visrssi.models.catalogue import MODEL_FILES
from visrssi.models.families import NEURAL
from visrssi.models.folder import ModelFolderError
from visrssi.models.job import ModelJob
from visrssi.models.run import main
from visrssi.testing.models_toy import write_toy_dataset

DEFAULTS = config.validate({"train": {"max_epochs": 1}})


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_toy_dataset(tmp_path_factory.mktemp("toy"), segments=4, seconds=40)


def trained(name, dataset, folder) -> LocatingModel:
    outputs = {key: folder / file for key, file in MODEL_FILES.items()}
    main(ModelJob.from_config(DEFAULTS, name), dataset, outputs)
    return LocatingModel(folder)


@pytest.mark.parametrize("name", NEURAL)
def test_onnxruntime_gives_torchs_positions_from_raw_dbm(name, dataset, tmp_path):
    model = trained(name, dataset, tmp_path)
    windows = model.windows(pd.read_parquet(dataset["test"]))
    expected = model.predict(windows)
    path = export_onnx(model, tmp_path / "model.onnx")
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    raw = normalize.to_dbm(windows.features, model.columns, model.recorded.norm).astype(np.float32)
    got = session.run(None, {INPUT: raw})[0]
    assert got.shape == expected.shape == (len(windows), 2)
    assert np.abs(got - expected).max() <= 1e-5
    assert np.ptp(got[:, 0]) > 100 * 1e-5  # the positions vary far more than the tolerance
    meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert meta["model"] == name and meta["steps"] == str(windows.features.shape[1])


def test_a_model_that_is_not_a_network_is_refused_by_name(dataset, tmp_path):
    with pytest.raises(ModelFolderError, match="'knn' is not a network"):
        export_onnx(trained("knn", dataset, tmp_path), tmp_path / "model.onnx")
