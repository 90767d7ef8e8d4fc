"""The only module that reads or writes files. Every write is atomic.

A file is written to a temporary name in its target folder, flushed to disk
and renamed over the target, so an interrupted run never leaves a
half-written file that looks complete.
"""

from __future__ import annotations

import csv
import io as _io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .errors import DataError, ScenarioError, TwostageError
from .sim.references import Tabulated


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + fsync + rename)."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    except OSError as exc:
        raise TwostageError(f"cannot write {str(path)!r}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 text atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _finite_or_none(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(v) for v in value]
    return value


def json_text(data: dict[str, Any]) -> str:
    """``data`` as indented JSON; arrays become lists, non-finite floats null."""
    clean = _finite_or_none(json.loads(json.dumps(data, default=_json_default)))
    return json.dumps(clean, indent=2, allow_nan=False) + "\n"


def _text_cell(text: str) -> str:
    if any(c in text for c in ',"\n\r'):
        return '"' + text.replace('"', '""') + '"'
    return text


def csv_text(columns: dict[str, np.ndarray]) -> str:
    """Named columns (units in the names) as CSV text: numbers as %.10g, text as is.

    Text cells with a comma, a quote or a line break are quoted as RFC 4180 says.
    """
    names = list(columns)
    if not names:
        return "\n"
    cells: list[list[str]] = []
    for name in names:
        col = np.asarray(columns[name])
        if col.dtype.kind in "USO":
            cells.append([_text_cell(str(v)) for v in col])
        else:
            cells.append([f"{v:.10g}" for v in col.astype(float)])
    lines = [",".join(names)] + [",".join(row) for row in zip(*cells)]
    return "\n".join(lines) + "\n"


def write_json(path: str | Path, data: dict[str, Any]) -> Path:
    """Write ``data`` as indented JSON atomically (see :func:`json_text`)."""
    return atomic_write_text(path, json_text(data))


def write_csv(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write named columns as CSV atomically (see :func:`csv_text`)."""
    return atomic_write_text(path, csv_text(columns))


def read_reference_csv(path: str | Path) -> Tabulated:
    """A reference from a CSV with columns ``t_s`` and ``reference_kN`` (or ``reference_N``).

    Raises :class:`DataError` naming the file, the row and the problem.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise DataError(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    rows = list(csv.reader(_io.StringIO(text)))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise DataError(f"{str(path)!r}: empty file; expected columns t_s, reference_kN")
    header = [c.strip() for c in rows[0]]
    if "t_s" not in header:
        raise DataError(f"{str(path)!r}: no column 't_s' in header {header}")
    if "reference_kN" in header:
        col, scale = header.index("reference_kN"), 1e3
    elif "reference_N" in header:
        col, scale = header.index("reference_N"), 1.0
    else:
        raise DataError(
            f"{str(path)!r}: no column 'reference_kN' (or 'reference_N') in header {header}")
    tcol = header.index("t_s")
    times, values = [], []
    for i, row in enumerate(rows[1:], start=2):
        try:
            times.append(float(row[tcol]))
            values.append(float(row[col]) * scale)
        except (ValueError, IndexError):
            raise DataError(f"{str(path)!r}, row {i}: not a number: {row}") from None
    t, v = np.array(times), np.array(values)
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
        bad = int(np.argmin(np.isfinite(t) & np.isfinite(v))) + 2
        raise DataError(f"{str(path)!r}, row {bad}: NaN or infinite value")
    try:
        return Tabulated(times=t, values=v, source=str(path))
    except ScenarioError as exc:
        raise DataError(str(exc)) from None
