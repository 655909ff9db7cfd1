"""A trained model folder, ready to locate: its recorded input chain and its predictor.

The chain is the pipeline's own: parse rules, the RSSI filter, windowing, interpolation and the training
split's z-score, each with the settings the model folder recorded at training (settings.json).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from visrssi.contract.site import Site, site_from_json
from visrssi.dataset import normalize
from visrssi.dataset.filters import apply_filter
from visrssi.dataset.settings import FilterSettings
from visrssi.dataset.interpolate import fill_session
from visrssi.dataset.settings import InterpolateSettings
from visrssi.dataset.window import window_session
from visrssi.dataset.settings import WindowSettings
from visrssi.models import folder as recorded
from visrssi.models.folder import ModelFolderError
from visrssi.models.families import family
from visrssi.models.sequences import Windows, build_windows
from visrssi.models.tracking import Tracker, wall_segments
from visrssi.models.settings import TrackSettings
from visrssi.parse.settings import ParseSettings

log = logging.getLogger(__name__)

NO_POSES = pd.DataFrame({"t": pd.Series(dtype="int64"), "x": pd.Series(dtype="float64"),
                         "y": pd.Series(dtype="float64"), "registered": pd.Series(dtype="bool")})


@dataclass
class InputRows:
    """The normalised rows of a session (one per target beacon and window) and the fill report."""

    table: pd.DataFrame
    fill_report: dict


class LocatingModel:
    """`model.pt` + `settings.json` of one folder of results/models/."""

    def __init__(self, folder: Path | str):
        self.folder = Path(folder)
        self.recorded = recorded.read(self.folder)
        self.site: Site = site_from_json(self.recorded.site, self.recorded.path)
        self.checkpoint = torch.load(self.folder / "model.pt", weights_only=False)
        self.name: str = self.checkpoint["model"]
        columns = list(self.recorded.norm["columns"])
        if self.checkpoint["gateways"] != columns:
            raise ModelFolderError(f"{self.folder}: model.pt reads {self.checkpoint['gateways']} but settings.json's "
                                   f"norm has {columns}; the folder mixes two trainings, retrain it")
        self.columns = columns
        self.parse_settings = ParseSettings.from_config(self.recorded.inputs)
        self.window_settings = WindowSettings.from_config(self.recorded.inputs)
        self.interpolate_settings = InterpolateSettings.from_config(self.recorded.inputs)
        self.max_gap_s = self.interpolate_settings.max_gap_s
        self.filter_settings = FilterSettings.from_config(self.recorded.inputs)
        # settings.json records the settings the model trained with (a search's choice where one ran)
        self._predictor = family(self.name).predictor(self.name, self.checkpoint, self.recorded.model_settings,
                                                      self.recorded.norm)
        self.localiser = getattr(self._predictor, "localiser", None)  # the torch module, for the networks

    # --- the input chain ----------------------------------------------------------------------
    def input_rows(self, readings: pd.DataFrame, session: str, poses: pd.DataFrame | None = None) -> InputRows:
        """Readings (the parse output) -> normalised rows; `poses` labels them as the pipeline does."""
        readings = apply_filter(readings, self.filter_settings)
        windows = window_session(readings, NO_POSES if poses is None else poses, self.site, session,
                                 self.window_settings)
        filled = fill_session(windows, self.interpolate_settings, labelled=poses is not None)
        return InputRows(normalize.apply(filled.table, self.recorded.norm, session), filled.report)

    def windows(self, rows: pd.DataFrame) -> Windows:
        return build_windows(rows, self.recorded.window_s, self.recorded.step_s)

    # --- prediction ---------------------------------------------------------------------------

    def tracker(self, seed: int) -> Tracker | None:
        """A fresh map-aware tracker for one target when training had `track.enabled`, else None."""
        saved = self.checkpoint.get("tracker")
        if not saved or not saved["settings"]["enabled"]:
            return None
        walls = wall_segments(self.site.floor_plan.walls if self.site.floor_plan else ())
        return Tracker(TrackSettings(**saved["settings"]), walls, np.array(saved["measurement_sd_m"]), seed)

    def predict(self, windows: Windows) -> np.ndarray:
        """(samples, 2) positions in site metres."""
        if len(windows) == 0:
            return np.zeros((0, 2), np.float32)
        return self._predictor(windows)
