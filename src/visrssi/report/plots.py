"""REC curves of all models in one figure, and the ablation's error against training size."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
import pandas as pd  # noqa: E402

from visrssi.models.catalogue import display_name  # noqa: E402

# Fixed metadata keeps the PNG bytes identical across runs with the same inputs.
PNG_METADATA = {"Software": None}


# One look per model: ten colours, then the same colours dashed, then dotted (matplotlib's tab10
# alone repeats after ten, and the catalogue holds more models).
COLOURS = [f"C{k}" for k in range(10)]
LINE_STYLES = ["-", "--", ":", "-."]


def model_styles(names: list[str]) -> dict[str, dict]:
    """A distinct colour and line style per model, in the given order."""
    return {name: {"color": COLOURS[k % len(COLOURS)], "linestyle": LINE_STYLES[(k // len(COLOURS)) % len(LINE_STYLES)]}
            for k, name in enumerate(names)}


def rec_figure(rec_paths: dict[str, Path | str], out: Path | str) -> None:
    figure, axes = plt.subplots(figsize=(7, 4.5))
    styles = model_styles(list(rec_paths))
    for name, path in rec_paths.items():
        curve = pd.read_csv(path)
        axes.step(curve["error_m"], curve["fraction"], where="post", label=display_name(name), **styles[name])
    axes.set(xlabel="error threshold (m)", ylabel="fraction of test samples within",
             title="REC curves (test split)", ylim=(0, 1.01), xlim=(0, None))
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8, loc="lower right")
    figure.tight_layout()
    figure.savefig(out, dpi=110, metadata=PNG_METADATA)
    plt.close(figure)


def ablation_figure(table: pd.DataFrame, model: str, out: Path | str) -> None:
    """The test mean error over seeds at each share, its error bars the spread over seeds."""
    figure, axes = plt.subplots(figsize=(5, 3.5))
    axes.errorbar(table["train_percent"], table["seed_mean_m"], yerr=table["seed_spread_m"], marker="o", capsize=3)
    seeds = int(table["seeds"].max())
    axes.set(xlabel="share of the training data (%)", ylabel=f"test mean error (m) over {seeds} seeds ± spread",
             title=f"{display_name(model)}: training-size ablation")
    axes.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(out, dpi=110, metadata=PNG_METADATA)
    plt.close(figure)
