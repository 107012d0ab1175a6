"""The results folder of a sweep: checksummed files, a rebuildable index, quarantine.

Layout (see :mod:`ridecharge.analysis.sweep`)::

    results_dir/
        runs/<run_id>.parquet      one row; its SHA-256 in the file's metadata
        series/<run_id>.parquet    per-minute series; its SHA-256 in the metadata
        failed/<run_id>.json       a failed run; its SHA-256 in the record
        index.parquet              cache: each run's row, checksum and file stamps
        corrupt/                   files found corrupt, moved aside (never read)

The files in ``runs/`` are the truth. The index is a cache that saves
reading every run file: a run's cached row is used only when the run file
(and its series file) still has the size and modification time recorded
in the index and the cached row still matches its checksum; otherwise the
file itself is read and its checksum verified. An index that cannot be read
is rebuilt from ``runs/``. A run file that cannot be read or fails its
checksum (a truncated write, a disk error, an edit) is reported; a sweep
moves it (with its series) to ``corrupt/`` and runs it again.

The checksum of a run is the SHA-256 of the canonical JSON of its row
(sorted keys, NaN spelled ``NaN``); of a series, the SHA-256 of the column
names and :func:`pandas.util.hash_pandas_object` of its values; of a
failure record, of its canonical JSON without the checksum field.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import warnings
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

__all__ = ["CorruptResultWarning", "ScanResult", "load_failures", "load_results"]

_CHECKSUM_KEY = b"ridecharge.sha256"
_INDEX_COLUMNS = ("run_id", "sha256", "size", "mtime_ns", "series_size", "series_mtime_ns",
                  "row")  # fmt: skip
_FAILURE_COLUMNS = ["run_id", "kind", "error", "traceback", "time_utc", "case", "weather",
                    "willingness", "n_evs", "replicate", "seed"]  # fmt: skip


class CorruptResultWarning(UserWarning):
    """A stored result could not be read or failed its checksum (it is left out)."""


class _Corrupt(Exception):
    """A stored file is not what was written."""


def paths(results_dir: Path) -> tuple[Path, Path, Path]:
    """The ``runs``, ``series`` and ``failed`` folders of a results folder."""
    return results_dir / "runs", results_dir / "series", results_dir / "failed"


def atomic_write(path: Path, write: Callable[[Path], Any]) -> Path:
    """Write via a hidden temporary file in the same folder, then ``os.replace``."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return path


def listing(folder: Path, suffix: str) -> dict[str, Path]:
    """Finished files of a folder by run id (hidden temporary files left out)."""
    if not folder.is_dir():
        return {}
    return {p.name[: -len(suffix)]: p for p in folder.iterdir()
            if p.name.endswith(suffix) and not p.name.startswith(".")}  # fmt: skip


def remove_stale_tmp(results_dir: Path) -> None:
    """Delete temporary files left by a killed writer (its pid no longer runs)."""
    for folder in (*paths(results_dir), results_dir):
        if not folder.is_dir():
            continue
        for p in folder.glob(".*.tmp"):
            try:
                pid = int(p.name.rsplit(".", 2)[-2])
                if pid != os.getpid():
                    os.kill(pid, 0)
                    continue
            except ProcessLookupError:
                pass
            except (ValueError, PermissionError, OSError):
                continue
            with contextlib.suppress(FileNotFoundError):
                p.unlink()


# ------------------------------------------------------------------ checksums
def _row_text(row: dict[str, Any]) -> str:
    return json.dumps(row, sort_keys=True, separators=(",", ":"), allow_nan=True)


def _sha(text: str | bytes) -> str:
    return hashlib.sha256(text.encode() if isinstance(text, str) else text).hexdigest()


def _series_digest(frame: pd.DataFrame) -> str:
    names = json.dumps([str(c) for c in frame.columns]).encode()
    values = pd.util.hash_pandas_object(frame, index=False).to_numpy()
    return _sha(names + values.tobytes())


def write_run(path: Path, row: dict[str, Any]) -> None:
    """Write one result row with its checksum (atomically)."""
    table = pa.Table.from_pylist([row])  # pyarrow directly: 5x faster than pandas here
    table = table.replace_schema_metadata({_CHECKSUM_KEY: _sha(_row_text(row)).encode()})
    atomic_write(path, lambda p: pq.write_table(table, p))


def write_series(path: Path, series: pd.DataFrame) -> None:
    """Write a run's per-minute series with its checksum (atomically)."""
    table = pa.Table.from_pandas(series, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[_CHECKSUM_KEY] = _series_digest(series).encode()
    table = table.replace_schema_metadata(meta)
    atomic_write(path, lambda p: pq.write_table(table, p))


def read_run(path: Path) -> dict[str, Any]:
    """The row of a run file, checksum verified.

    Raises
    ------
    _Corrupt
        If the file cannot be read, holds other than one row, has no
        checksum or fails it.
    """
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _Corrupt(f"unreadable ({type(exc).__name__}: {exc})") from None
    want = (table.schema.metadata or {}).get(_CHECKSUM_KEY)
    rows = table.to_pylist()
    if len(rows) != 1:
        raise _Corrupt(f"holds {len(rows)} rows instead of 1")
    if want is None:
        raise _Corrupt("carries no checksum")
    if _sha(_row_text(rows[0])) != want.decode():
        raise _Corrupt("fails its checksum")
    return rows[0]


def read_series(path: Path) -> pd.DataFrame:
    """A run's series, checksum verified (raises ``_Corrupt`` otherwise)."""
    try:
        table = pq.read_table(path)
        frame = table.to_pandas()
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise _Corrupt(f"unreadable ({type(exc).__name__}: {exc})") from None
    want = (table.schema.metadata or {}).get(_CHECKSUM_KEY)
    if want is None:
        raise _Corrupt("carries no checksum")
    if _series_digest(frame) != want.decode():
        raise _Corrupt("fails its checksum")
    return frame


def failure_record(record: dict[str, Any]) -> str:
    """JSON text of a failure record with its checksum."""
    body = {k: v for k, v in record.items() if k != "sha256"}
    return json.dumps({**body, "sha256": _sha(_row_text(body))}, indent=2)


def read_failure(path: Path) -> dict[str, Any]:
    """A failure record, checksum verified (raises ``_Corrupt`` otherwise)."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise _Corrupt(f"unreadable ({type(exc).__name__}: {exc})") from None
    if not isinstance(record, dict) or "sha256" not in record:
        raise _Corrupt("carries no checksum")
    body = {k: v for k, v in record.items() if k != "sha256"}
    if _sha(_row_text(body)) != record["sha256"]:
        raise _Corrupt("fails its checksum")
    return record


# ------------------------------------------------------------------ scanning
@dataclass
class ScanResult:
    """What a scan of a results folder found.

    Attributes
    ----------
    rows : dict
        Verified result row by run id.
    entries : dict
        Index entry by run id (for rewriting the index).
    failures : dict
        Verified failure record by run id.
    problems : list of str
        One line per corrupt file (and per unreadable index).
    """

    rows: dict[str, dict[str, Any]]
    entries: dict[str, dict[str, Any]]
    failures: dict[str, dict[str, Any]]
    problems: list[str]


def index_entry(run_path: Path, row: dict[str, Any], series_path: Path | None) -> dict[str, Any]:
    """The index entry of a verified run: its row, checksum and file stamps."""
    st = run_path.stat()
    sst = series_path.stat() if series_path is not None and series_path.is_file() else None
    text = _row_text(row)
    return {"run_id": run_path.name[: -len(".parquet")], "sha256": _sha(text),
            "size": st.st_size, "mtime_ns": st.st_mtime_ns,
            "series_size": -1 if sst is None else sst.st_size,
            "series_mtime_ns": -1 if sst is None else sst.st_mtime_ns, "row": text}  # fmt: skip


def _read_index(results_dir: Path, problems: list[str]) -> dict[str, dict[str, Any]]:
    path = results_dir / "index.parquet"
    if not path.is_file():
        return {}
    try:
        table = pq.read_table(path)
        if tuple(table.column_names) != _INDEX_COLUMNS:
            raise ValueError(f"columns {table.column_names}")
        return {e["run_id"]: e for e in table.to_pylist()}
    except (pa.ArrowException, OSError, ValueError) as exc:
        problems.append(f"index.parquet is unreadable ({type(exc).__name__}); rebuilt from runs/")
        return {}


def _quarantine(results_dir: Path, path: Path) -> Path:
    folder = results_dir / "corrupt"
    folder.mkdir(exist_ok=True)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S%f")
    target = folder / f"{path.parent.name}-{path.name}.{stamp}"
    os.replace(path, target)
    return target


def scan(results_dir: Path, *, quarantine: bool) -> ScanResult:
    """Verify every stored run and failure of a results folder.

    Parameters
    ----------
    results_dir : Path
    quarantine : bool
        Move corrupt files to ``corrupt/`` (a sweep does, so that they are
        run again); else only report them.
    """
    runs, series_dir, failed = paths(results_dir)
    problems: list[str] = []
    cached = _read_index(results_dir, problems)
    out = ScanResult({}, {}, {}, problems)
    for run_id, path in sorted(listing(runs, ".parquet").items()):
        series_path = series_dir / f"{run_id}.parquet"
        has_series = series_path.is_file()
        try:
            entry = cached.get(run_id)
            st = path.stat()
            sst = series_path.stat() if has_series else None
            if (entry is not None and entry["size"] == st.st_size
                    and entry["mtime_ns"] == st.st_mtime_ns
                    and entry["series_size"] == (-1 if sst is None else sst.st_size)
                    and entry["series_mtime_ns"] == (-1 if sst is None else sst.st_mtime_ns)
                    and _sha(entry["row"]) == entry["sha256"]):
                row = json.loads(entry["row"])
            else:
                row = read_run(path)
                if has_series:
                    read_series(series_path)
                entry = index_entry(path, row, series_path)
        except (_Corrupt, OSError) as exc:
            moved = ""
            if quarantine:
                _quarantine(results_dir, path)
                if has_series:
                    _quarantine(results_dir, series_path)
                moved = "; moved to corrupt/ and run again"
            problems.append(f"runs/{run_id}.parquet {exc}{moved}")
            continue
        out.rows[run_id] = row
        out.entries[run_id] = entry
    for run_id, path in sorted(listing(failed, ".json").items()):
        try:
            out.failures[run_id] = read_failure(path)
        except _Corrupt as exc:
            moved = ""
            if quarantine:
                _quarantine(results_dir, path)
                moved = "; moved to corrupt/, the run is run again"
            problems.append(f"failed/{run_id}.json {exc}{moved}")
    return out


def write_index(results_dir: Path, entries: Iterable[dict[str, Any]]) -> None:
    """Rewrite the index from verified entries (atomically)."""
    rows = sorted(entries, key=lambda e: e["run_id"])
    columns = {c: [e[c] for e in rows] for c in _INDEX_COLUMNS}
    table = pa.table({c: pa.array(v, type=pa.string() if c in ("run_id", "sha256", "row")
                                  else pa.int64()) for c, v in columns.items()})  # fmt: skip
    atomic_write(results_dir / "index.parquet", lambda p: pq.write_table(table, p))


def frame_of(rows: Iterable[dict[str, Any]], spec_columns: Iterable[str]) -> pd.DataFrame:
    """Result rows as one DataFrame sorted by run id."""
    rows = list(rows)
    if not rows:
        return pd.DataFrame(columns=list(spec_columns))
    frame = pd.DataFrame(rows)
    return frame.sort_values("run_id", kind="stable").reset_index(drop=True)


def load_results(results_dir: str | Path, *, run_ids: Iterable[str] | None = None,
                 spec_columns: Iterable[str] = ("run_id",)) -> pd.DataFrame:
    """All finished, verified runs of a results folder as one DataFrame.

    Uses ``index.parquet`` for the runs whose files it still describes and
    reads (and verifies) the others; the files are the truth, the index a
    cache. A corrupt file is left out with a :class:`CorruptResultWarning`
    (a sweep over the folder moves it aside and runs it again).

    Parameters
    ----------
    results_dir : str or Path
        Folder written by :func:`ridecharge.analysis.sweep.run_sweep`.
    run_ids : iterable of str, optional
        Keep only these runs (e.g. ``[s.run_id for s in specs]``).
    spec_columns : iterable of str
        Columns of an empty result.

    Returns
    -------
    DataFrame
        One row per run: the spec columns, the metrics, ``elapsed_s`` [s];
        sorted by ``run_id``.

    Raises
    ------
    FileNotFoundError
        If ``results_dir`` does not exist.
    """
    results_dir = Path(results_dir)
    if not results_dir.is_dir():
        raise FileNotFoundError(
            f"results_dir = {str(results_dir)!r} does not exist; run a sweep into it first.")
    found = scan(results_dir, quarantine=False)
    _warn(found.problems)
    rows = list(found.rows.values())
    if run_ids is not None:
        wanted = set(run_ids)
        rows = [r for r in rows if r["run_id"] in wanted]
    return frame_of(rows, spec_columns)


def _warn(problems: list[str]) -> None:
    if problems:
        warnings.warn("corrupt results left out (rerun the sweep to run them again): "
                      + "; ".join(problems), CorruptResultWarning, stacklevel=3)


def load_failures(results_dir: str | Path) -> pd.DataFrame:
    """Failed runs of a results folder: run_id, kind, error, traceback, time, spec columns.

    A record that cannot be read or fails its checksum is left out with a
    :class:`CorruptResultWarning`.

    Parameters
    ----------
    results_dir : str or Path
        Folder written by :func:`ridecharge.analysis.sweep.run_sweep`.

    Returns
    -------
    DataFrame
        One row per ``failed/<run_id>.json`` (empty if none).
    """
    _, _, failed = paths(Path(results_dir))
    rows, problems = [], []
    for run_id, path in sorted(listing(failed, ".json").items()):
        try:
            record = read_failure(path)
        except _Corrupt as exc:
            problems.append(f"failed/{run_id}.json {exc}")
            continue
        spec = record.get("spec", {})
        rows.append({
            "run_id": run_id, "kind": record.get("kind"), "error": record.get("error"),
            "traceback": record.get("traceback"), "time_utc": record.get("time_utc"),
            **{k: spec.get(k) for k in ("case", "weather", "willingness", "n_evs",
                                         "replicate", "seed")},
        })  # fmt: skip
    _warn(problems)
    return pd.DataFrame(rows, columns=_FAILURE_COLUMNS)


def scalar(name: str, value: Any) -> Any:
    """A metric value as a plain scalar (None -> nan); raises TypeError otherwise."""
    if isinstance(value, np.generic):
        value = value.item()
    if value is None:
        return math.nan
    if not isinstance(value, bool | int | float | str):
        raise TypeError(f"metric {name!r} = {value!r} is not a scalar (number, bool or string).")
    return value
