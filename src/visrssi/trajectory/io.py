"""A session's trajectory file (`trajectory.csv` or `.parquet`, docs/data-format.md): read, checked, written.

Columns: `t` (ISO-8601, epoch seconds or epoch nanoseconds), `x`, `y` and optional `z`, `yaw` (rad,
counter-clockwise from +x), in the site frame. Read back, `t` is always UTC nanoseconds (int64).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from visrssi.contract.sessions import TrajectoryError

REQUIRED = ("t", "x", "y")
OPTIONAL = ("z", "yaw")
TIME_UNITS = ("auto", "iso", "s", "ms", "us", "ns")
_NS_PER = {"s": 10**9, "ms": 10**6, "us": 10**3, "ns": 1}
# Epoch seconds of today are about 1.8e9 and epoch nanoseconds about 1.8e18; `auto` tells them apart
# by size and refuses what lies between (ms, us), which a file must then name.
_AUTO_SECONDS_BELOW = 1e11
_AUTO_NS_ABOVE = 1e16


def to_epoch_ns(values: pd.Series, unit: str = "auto", where: str = "t") -> np.ndarray:
    """Times as UTC ns: ISO-8601 strings (no zone: UTC), or numbers in `unit` since the epoch."""
    if unit not in TIME_UNITS:
        raise TrajectoryError(f"{where}: time unit '{unit}' is not one of {', '.join(TIME_UNITS)}")
    numeric = pd.to_numeric(values, errors="coerce")
    if unit == "iso" or (unit == "auto" and numeric.isna().all() and values.notna().any()):
        parsed = pd.to_datetime(values, format="ISO8601", utc=True, errors="coerce")
        bad = parsed.isna()
        if bad.any():
            raise TrajectoryError(f"{where}: row {int(np.flatnonzero(bad)[0])}: '{values.iloc[np.flatnonzero(bad)[0]]}' "
                                  "is not an ISO-8601 time")
        return parsed.dt.as_unit("ns").to_numpy(dtype="datetime64[ns]").view("int64")
    bad = numeric.isna() | ~np.isfinite(numeric)
    if bad.any():
        raise TrajectoryError(f"{where}: row {int(np.flatnonzero(bad)[0])}: '{values.iloc[np.flatnonzero(bad)[0]]}' "
                              "is not a time (ISO-8601, or a number since the epoch)")
    if unit == "auto":
        largest = float(numeric.abs().max())
        if largest < _AUTO_SECONDS_BELOW:
            unit = "s"
        elif largest > _AUTO_NS_ABOVE:
            unit = "ns"
        else:
            raise TrajectoryError(f"{where}: times like {largest:.0f} are neither epoch seconds nor epoch "
                                  "nanoseconds; give them in one of those (or name the unit where an option allows)")
    if unit == "ns" and pd.api.types.is_integer_dtype(numeric):
        return numeric.to_numpy(dtype=np.int64)
    return np.round(numeric.to_numpy(dtype=np.float64) * _NS_PER[unit]).astype(np.int64)


def read_trajectory(path: Path | str) -> pd.DataFrame:
    """The trajectory sorted by time: t (UTC ns), x, y and, where the file has them, z and yaw."""
    path = Path(path)
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except FileNotFoundError:
        raise TrajectoryError(f"{path}: no such trajectory file (see docs/data-format.md)") from None
    except (ValueError, OSError, pd.errors.ParserError) as err:
        raise TrajectoryError(f"{path}: cannot be read as {path.suffix[1:]} ({err})") from None
    missing = [c for c in REQUIRED if c not in frame.columns]
    if missing:
        raise TrajectoryError(f"{path}: no column {', '.join(missing)}; a trajectory needs t, x, y "
                              "(and optional z, yaw), see docs/data-format.md")
    if frame.empty:
        raise TrajectoryError(f"{path}: the trajectory has no rows")
    out = pd.DataFrame({"t": to_epoch_ns(frame["t"], where=str(path))})
    for column in ("x", "y", *OPTIONAL):
        if column not in frame.columns:
            continue
        values = pd.to_numeric(frame[column], errors="coerce")
        bad = ~np.isfinite(values.to_numpy(dtype=np.float64))
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise TrajectoryError(f"{path}: row {row}: {column} '{frame[column].iloc[row]}' is not a finite number")
        out[column] = values.to_numpy(dtype=np.float64)
    out = out.sort_values("t", kind="stable", ignore_index=True)
    repeated = out["t"].duplicated()
    if repeated.any():
        raise TrajectoryError(f"{path}: time {out['t'][repeated].iloc[0]} ns appears twice; one pose per time")
    return out


def write_trajectory(frame: pd.DataFrame, path: Path | str) -> None:
    """t as integer epoch ns, then x, y and whichever of z, yaw the frame has."""
    columns = [c for c in (*REQUIRED, *OPTIONAL) if c in frame.columns]
    table = frame[columns].astype({"t": "int64"})
    if Path(path).suffix == ".parquet":
        table.to_parquet(path, index=False)
    else:
        table.to_csv(path, index=False, float_format="%.6f", lineterminator="\n")
