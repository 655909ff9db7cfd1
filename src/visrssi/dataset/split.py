"""Split the filled windows of all sessions into train, val and test without leaks.

All target beacons ride the same robot, so rows at the same moment always go to the same split.
- `sequential`: the sessions in time order, cut into three contiguous time ranges whose row counts
  are closest to the fractions.
- `bhattacharyya`: contiguous time blocks are dealt to the splits so that the splits' 2-D label
  histograms match: a seeded greedy deal close to the fractions, then a local search (block moves
  and swaps) that maximises the mean pairwise Bhattacharyya coefficient while keeping every fraction
  within `tolerance`. A block lasts the recording's time over `blocks`, and at least `block_s`: a
  short walk needs short blocks to deal at all, while a long one keeps the history its sequence
  windows need, since no window crosses a block of another split.
With `guard_s` > 0, the training rows within `guard_s` of a val or test row of their session become
the guard: a row a second from a held-out one stands at nearly the same spot, so training on it makes
val and test read optimistic. The buffer comes out of train, as blocked cross-validation's does
(Roberts et al. 2017, Ecography 40:913), so val and test keep every row they were dealt; the guard
rows stay in the dataset, in a table of their own that no model reads.
Afterwards `segment` numbers the runs of rows that share session, beacon, part (a split or the
guard) and gap-free segment, uniquely across the dataset, so sequence windows built inside a segment
never cross a split or a gap.
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pandas as pd

from visrssi.dataset.contract import GUARD, PARTS, SPLITS
from visrssi.dataset.io import write_json, write_table
from visrssi.dataset.settings import SplitSettings

log = logging.getLogger(__name__)

PAIRS = list(itertools.combinations(range(len(SPLITS)), 2))
RESTARTS = 4  # seeded starting deals of the local search; the best one wins
SWAP_CANDIDATES = 24  # per split pair and side: the blocks whose single move scores best


class SplitError(ValueError):
    """The split cannot meet its settings; the message says which setting to change."""


@dataclass
class SplitResult:
    tables: dict[str, pd.DataFrame]
    report: dict


def time_order(table: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """Per row: the session's rank (sessions ordered by their first window) and the time's rank."""
    first = table.groupby("session", sort=True)["t"].min().sort_values(kind="stable")
    rank = pd.Series(np.arange(len(first)), index=first.index)
    session_rank = rank.reindex(table["session"]).to_numpy()
    t = table["t"].to_numpy(dtype=np.int64)
    moments = np.stack([session_rank, t], axis=1)
    _, time_rank = np.unique(moments, axis=0, return_inverse=True)
    return session_rank, time_rank.ravel()


def block_length_s(table: pd.DataFrame, settings: SplitSettings) -> float:
    """The blocks' length: the sessions' walked time over `blocks`, at least `block_s`."""
    spans = table.groupby("session")["t"].agg(lambda t: t.max() - t.min())
    return max(float(settings.block_s), float(spans.sum()) / 1e9 / settings.blocks)


def time_blocks(table: pd.DataFrame, session_rank: np.ndarray, block_s: float) -> np.ndarray:
    """Per row: a block id, numbering `block_s`-long stretches of each session in time order."""
    t = table["t"].to_numpy(dtype=np.int64)
    start = pd.Series(t).groupby(session_rank).transform("min").to_numpy()
    index = (t - start) // int(round(block_s * 1e9))
    _, block = np.unique(np.stack([session_rank, index], axis=1), axis=0, return_inverse=True)
    return block.ravel()


def sequential_assignment(time_rank: np.ndarray, fractions: tuple[float, ...]) -> np.ndarray:
    """Split per row: each moment goes where the middle of its rows falls on the cumulative fractions."""
    rows = np.bincount(time_rank).astype(np.float64)
    middle = (np.cumsum(rows) - rows / 2) / rows.sum()
    per_moment = np.searchsorted(np.cumsum(fractions)[:-1], middle, side="right")
    return per_moment[time_rank]


def guard_rows(session_rank: np.ndarray, t: np.ndarray, split: np.ndarray, guard_s: float) -> np.ndarray:
    """Per row: whether it is a training row within `guard_s` of a val or test row of its session."""
    guard = np.zeros(len(t), dtype=bool)
    if guard_s <= 0:
        return guard
    reach = int(round(guard_s * 1e9))
    for session in np.unique(session_rank):  # one step per session, not per row
        held = np.sort(t[(session_rank == session) & (split > 0)])
        train = np.flatnonzero((session_rank == session) & (split == 0))
        if not len(held) or not len(train):
            continue
        after = np.searchsorted(held, t[train]).clip(max=len(held) - 1)
        before = (after - 1).clip(min=0)
        nearest = np.minimum(np.abs(held[after] - t[train]), np.abs(held[before] - t[train]))
        guard[train] = nearest <= reach
    return guard


def label_histograms(x: np.ndarray, y: np.ndarray, group: np.ndarray, n_groups: int, bin_m: float
                     ) -> np.ndarray:
    """Counts of labels per grid cell (`bin_m` square) for each group: shape (n_groups, cells)."""
    ix = np.floor((x - x.min()) / bin_m).astype(np.int64)
    iy = np.floor((y - y.min()) / bin_m).astype(np.int64)
    cell = ix * (iy.max() + 1) + iy
    n_cells = int(cell.max()) + 1
    return np.bincount(group * n_cells + cell, minlength=n_groups * n_cells).reshape(n_groups, n_cells)


def _root_density(counts: np.ndarray) -> np.ndarray:
    return np.sqrt(counts / np.maximum(counts.sum(axis=-1, keepdims=True), 1))


def bhattacharyya(p_counts: np.ndarray, q_counts: np.ndarray) -> np.ndarray:
    """Bhattacharyya coefficient sum(sqrt(p * q)) of histograms given as counts (last axis = cells)."""
    return (_root_density(p_counts) * _root_density(q_counts)).sum(axis=-1)


class _BlockDeal:
    """Scores deals of blocks to splits: mean pairwise coefficient, minus a steep penalty per unit
    of fraction outside the tolerance, so feasibility always comes first."""

    PENALTY = 100.0

    def __init__(self, hist: np.ndarray, fractions, tolerance: float):
        # Counts are exact in float32 (< 2**24), and the candidate arrays are 3x faster to score.
        self.hist = hist.astype(np.float32)
        self.sizes = hist.sum(axis=1).astype(np.float64)
        self.total = self.sizes.sum()
        self.fractions = np.asarray(fractions)
        self.tolerance = tolerance

    def violation(self, counts: np.ndarray) -> np.ndarray:
        """counts: (..., 3) rows per split -> the summed excess over the tolerance."""
        excess = np.abs(counts / self.total - self.fractions) - self.tolerance
        return np.clip(excess, 0, None).sum(axis=-1)

    def score(self, split_hist: np.ndarray) -> np.ndarray:
        """split_hist: (..., 3, cells)."""
        roots = _root_density(split_hist)
        coefficient = sum((roots[..., i, :] * roots[..., j, :]).sum(axis=-1) for i, j in PAIRS) / len(PAIRS)
        return coefficient - self.PENALTY * self.violation(split_hist.sum(axis=-1))

    def split_hist(self, assign: np.ndarray) -> np.ndarray:
        return np.stack([self.hist[assign == k].sum(axis=0) for k in range(len(SPLITS))])

    def initial(self, rng: np.random.Generator) -> np.ndarray:
        """Blocks in random order, each to the split furthest below its fraction."""
        assign = np.empty(len(self.hist), dtype=np.int64)
        filled = np.zeros(len(SPLITS))
        for block in rng.permutation(len(self.hist)):  # one step per block, not per row
            k = int(np.argmax(self.fractions - filled / self.total))
            assign[block] = k
            filled[k] += self.sizes[block]
        return assign

    def improve(self, assign: np.ndarray) -> tuple[np.ndarray, float]:
        """Best-improvement local search over single moves and swaps until nothing helps."""
        assign = assign.copy()
        current = self.split_hist(assign)
        best = float(self.score(current))
        for _ in range(20 * len(self.hist)):
            moves = self._moves(assign, current)
            candidates = list(moves.values()) + self._swaps(current, moves)
            score, change = max(((float(s.max()), c[int(np.argmax(s))]) for c, s in candidates if len(s)),
                                key=lambda pair: pair[0])
            if score <= best + 1e-12:
                break
            for block, k in change:
                current[assign[block]] -= self.hist[block]
                current[k] += self.hist[block]
                assign[block] = k
            best = score
        return assign, best

    def _trial(self, current: np.ndarray, source: int, target: int, delta: np.ndarray) -> np.ndarray:
        """Split histograms after moving `delta` (candidates x cells) from `source` to `target`."""
        trial = np.empty((len(delta),) + current.shape, dtype=current.dtype)
        trial[:] = current
        trial[:, source] -= delta
        trial[:, target] += delta
        return trial

    def _moves(self, assign, current) -> dict:
        """(source, target) -> every such block move as [[block, target]] changes, and their scores."""
        out = {}
        for source, target in itertools.permutations(range(len(SPLITS)), 2):
            blocks = np.flatnonzero(assign == source)
            changes = np.stack([blocks, np.full_like(blocks, target)], axis=1)[:, None, :]
            out[source, target] = (changes, self.score(self._trial(current, source, target, self.hist[blocks])))
        return out

    def _swaps(self, current, moves) -> list:
        """Swaps between the best-moving blocks of each pair of splits, and their scores."""
        def best_blocks(source, target):
            changes, scores = moves[source, target]
            return changes[np.argsort(-scores, kind="stable")[:SWAP_CANDIDATES], 0, 0]

        out = []
        for i, j in PAIRS:
            a, b = (grid.ravel() for grid in np.meshgrid(best_blocks(i, j), best_blocks(j, i), indexing="ij"))
            changes = np.stack([np.stack([a, np.full_like(a, j)], axis=1),
                                np.stack([b, np.full_like(b, i)], axis=1)], axis=1)
            out.append((changes, self.score(self._trial(current, i, j, self.hist[a] - self.hist[b]))))
        return out


def balanced_assignment(hist: np.ndarray, settings: SplitSettings, block_s: float) -> np.ndarray:
    """Split per block maximising the label-histogram match within the fraction tolerance."""
    deal = _BlockDeal(hist, settings.fractions, settings.tolerance)
    rng = np.random.default_rng(settings.seed)
    best_assign, best_score = None, -np.inf
    for _ in range(RESTARTS):
        assign, score = deal.improve(deal.initial(rng))
        if score > best_score:
            best_assign, best_score = assign, score
    counts = np.bincount(best_assign, weights=deal.sizes, minlength=len(SPLITS))
    if deal.violation(counts) > 0:
        achieved = ", ".join(f"{s} {c / deal.total:.3f}" for s, c in zip(SPLITS, counts))
        raise SplitError(
            f"the {len(hist)} blocks of {block_s:g} s (split.block_s {settings.block_s:g}, split.blocks "
            f"{settings.blocks}) cannot meet split.fractions {list(settings.fractions)} within "
            f"±{settings.tolerance} (best: {achieved}); lower split.block_s, raise split.blocks or record more data")
    return best_assign


def assign_splits(table: pd.DataFrame, settings: SplitSettings) -> SplitResult:
    """Split the concatenated filled tables of all sessions; see the module docstring."""
    if table.empty:
        raise SplitError("no complete windows in any session; see results/interpolate/*.json for why")
    session_rank, time_rank = time_order(table)
    block_s = block_length_s(table, settings)
    block = time_blocks(table, session_rank, block_s)
    x, y = table["x"].to_numpy(), table["y"].to_numpy()
    if settings.method == "sequential":
        dealt = sequential_assignment(time_rank, settings.fractions)
    else:
        hist = label_histograms(x, y, block, int(block.max()) + 1, settings.bin_m)
        dealt = balanced_assignment(hist, settings, block_s)[block]
    # Each row's part: its split's index in PARTS, or the guard's.
    part = np.where(guard_rows(session_rank, table["t"].to_numpy(np.int64), dealt, settings.guard_s),
                    PARTS.index(GUARD), dealt)

    order = np.lexsort((table["t"].to_numpy(), pd.factorize(table["beacon"], sort=True)[0], session_rank))
    ordered = table.iloc[order].reset_index(drop=True)
    part, dealt, session_rank, block = part[order], dealt[order], session_rank[order], block[order]
    beacon = pd.factorize(ordered["beacon"])[0]
    local = ordered["segment"].to_numpy()
    starts = np.r_[True, (np.diff(session_rank) != 0) | (np.diff(beacon) != 0)
                   | (np.diff(local) != 0) | (np.diff(part) != 0)]
    ordered["segment"] = np.cumsum(starts) - 1

    used = part < len(SPLITS)  # the histograms and the coverage are of the rows the models read
    hist = label_histograms(ordered["x"].to_numpy()[used], ordered["y"].to_numpy()[used], part[used],
                            len(SPLITS), settings.bin_m)
    report = _report(ordered, part, dealt, block, hist, settings, block_s)
    tables = {name: ordered[part == k].reset_index(drop=True) for k, name in enumerate(PARTS)}
    return SplitResult(tables=tables, report=report)


def train_coverage(hist: np.ndarray) -> dict[str, float]:
    """Per held-out split, the share of its rows in `bin_m` cells where train has rows: a model can
    only interpolate there, so a low share means val or test lie where train has no data."""
    visited = hist[0] > 0
    return {name: round(float(hist[k][visited].sum() / max(hist[k].sum(), 1)), 6)
            for k, name in enumerate(SPLITS) if k > 0}


def _report(ordered: pd.DataFrame, part: np.ndarray, dealt: np.ndarray, block: np.ndarray, hist: np.ndarray,
            settings: SplitSettings, block_s: float) -> dict:
    rows = np.bincount(part, minlength=len(PARTS))
    pairs = {}
    for i, j in PAIRS:
        coefficient = float(bhattacharyya(hist[i], hist[j]))
        pairs[f"{SPLITS[i]}-{SPLITS[j]}"] = {
            "coefficient": round(coefficient, 6),
            # -ln(0) is infinite, which JSON cannot hold: disjoint histograms have no distance (null).
            "distance": round(float(-np.log(coefficient)), 6) if coefficient > 0 else None,
        }
    # Runs of consecutive time that went to the same split, as [session, first t, last t].
    by_time = ordered.assign(part=part, block=block).sort_values(["block", "t"], kind="stable")
    starts = (by_time["part"].diff() != 0) | (by_time["session"] != by_time["session"].shift())
    runs = by_time.groupby(np.cumsum(starts.to_numpy()), sort=True).agg(
        part=("part", "first"), session=("session", "first"), first=("t", "min"), last=("t", "max"))
    ranges = {name: [] for name in PARTS}
    for run in runs.itertuples():  # one step per run of blocks, not per row
        ranges[PARTS[run.part]].append([str(run.session), int(run.first), int(run.last)])
    return {
        "method": settings.method,
        "seed": settings.seed,
        "block_s": settings.block_s,
        "blocks_requested": settings.blocks,
        "block_length_s": round(block_s, 3),
        "guard_s": settings.guard_s,
        "bin_m": settings.bin_m,
        "tolerance": settings.tolerance,
        "fractions": dict(zip(SPLITS, settings.fractions)),
        # The tolerance holds for the deal; the guard's rows are the share train was dealt beyond its own.
        "achieved": {name: round(float(rows[k] / rows.sum()), 6) for k, name in enumerate(PARTS)},
        "rows": {name: int(rows[k]) for k, name in enumerate(PARTS)},
        "blocks": {name: int(len(np.unique(block[dealt == k]))) for k, name in enumerate(SPLITS)},
        "segments": {name: int(ordered["segment"][part == k].nunique()) for k, name in enumerate(PARTS)},
        "bhattacharyya": pairs,
        "train_coverage": train_coverage(hist),
        "time_ranges": ranges,
    }


def main(filled: list[str], outputs: Mapping[str, str], report: str, settings: SplitSettings) -> None:
    table = pd.concat([pd.read_parquet(path) for path in filled], ignore_index=True)
    result = assign_splits(table, settings)
    log.info("split %s: achieved %s, Bhattacharyya %s, rows in cells train visits %s", settings.method,
             result.report["achieved"], {pair: v["coefficient"] for pair, v in result.report["bhattacharyya"].items()},
             result.report["train_coverage"])
    for name in PARTS:
        write_table(result.tables[name], outputs[name])
    write_json(result.report, report)
