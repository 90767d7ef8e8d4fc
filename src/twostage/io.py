"""The file-format edge: test-bench logs and reference files read; every write atomic
(:mod:`twostage.files`, re-exported here).

A file is written to a temporary name in its target folder, flushed to disk
and renamed over the target, so an interrupted run never leaves a
half-written file that looks complete.
"""

from __future__ import annotations

import math
from array import array
from pathlib import Path
from typing import Any

import numpy as np

from ._version import install_hint
from .errors import DataError, ScenarioError
from .files import TEMPORARY as TEMPORARY  # the writers, as io had them
from .files import atomic_write_bytes as atomic_write_bytes
from .files import atomic_write_text as atomic_write_text
from .files import csv_text as csv_text
from .files import json_text as json_text
from .files import remove_temporaries as remove_temporaries
from .files import write_csv as write_csv
from .files import write_json as write_json
from .sim.references import Tabulated
from .textfiles import csv_rows

LOG_COLUMNS = {
    "t": ("t", "time"),
    "voltage": ("voltage_applied", "voltage_measured", "voltage", "u", "v"),
    "force": ("force_measured", "force", "f", "load"),
    "displacement": ("displacement", "x", "position"),
    "current": ("current", "i"),
}
#: Units accepted in log headers and ``--units``: quantity -> {unit: factor to SI}.
LOG_UNITS = {
    "t": {"s": 1.0, "ms": 1e-3, "us": 1e-6},
    "voltage": {"V": 1.0, "kV": 1e3, "mV": 1e-3},
    "force": {"N": 1.0, "kN": 1e3},
    "displacement": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9},
    "current": {"A": 1.0, "mA": 1e-3},
}


def _split_header(name: str) -> tuple[str, str | None]:
    """``"force_kN"`` -> ``("force", "kN")``; a name without a known unit -> (name, None)."""
    name = name.strip()
    for units in LOG_UNITS.values():
        for unit in units:
            if name.endswith("_" + unit) and len(name) > len(unit) + 1:
                return name[:-len(unit) - 1].lower(), unit
    return name.lower(), None


#: Log formats by file suffix (anything else is read as CSV).
LOG_FORMATS = {".mat": "mat", ".mf4": "mdf", ".mdf": "mdf"}


def read_log(path: str | Path, units: dict[str, str] | None = None) -> Any:
    """A bench log: time, voltage, force (and optional displacement, current).

    Formats, by suffix: CSV (any other suffix), MATLAB ``.mat`` (v4 to v7, read by scipy:
    one numeric vector per variable, named like the CSV columns -- what ``twostage simulate
    --mat`` writes), and MDF4 ``.mf4`` / ``.mdf`` (the ASAM measurement format of bench
    loggers such as Vector CANape and ETAS INCA, read by ``asammdf``: ``pip install
    'twostage-actuator[mdf]'``).

    Units come from the names (``t_s``, ``voltage_V``, ``force_kN``, ``displacement_um``
    ...), from an MDF channel's own unit, or from ``units`` (``{"force": "kN"}``), which
    overrides both. Returns a validated :class:`twostage.ident.data.TestLog`; raises
    :class:`DataError` naming the file, the column or row and the problem.

    Parameters
    ----------
    path : str or Path
        The log file.
    units : dict of str, optional
        Quantity -> unit, over the names' (``--units``).
    """
    from .ident.data import prepare_log

    path = Path(path)
    units = dict(units or {})
    for q, u in units.items():
        if q not in LOG_UNITS:
            raise DataError(f"--units {q}={u}: unknown quantity; accepted "
                            + ", ".join(LOG_UNITS))
        if u not in LOG_UNITS[q]:
            raise DataError(f"--units {q}={u}: unknown unit; accepted "
                            + ", ".join(LOG_UNITS[q]))
    kind = LOG_FORMATS.get(path.suffix.lower(), "csv")
    if kind != "csv":  # read whole by their libraries: a regular file, of a bounded size
        _check_binary_log(path)
    reader = {"csv": _csv_log, "mat": _mat_log, "mdf": _mdf_log}[kind]
    return prepare_log(reader(path, units), source=str(path))


#: The largest MAT or MDF4 log read [bytes]: scipy and asammdf read a file whole, and
#: 2e6 samples (the most a log may hold, ``prepare_log``) of a few dozen float64 channels
#: are below 1 GiB.
MAX_LOG_BYTES = 2**30


def _check_binary_log(path: Path) -> None:
    """Refuse a MAT or MDF4 log that is not a regular file (a device or a pipe has no
    size to check) or is larger than :data:`MAX_LOG_BYTES`."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise DataError(f"{str(path)!r}: no such file") from None
    except OSError as exc:
        raise DataError(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    import stat

    if not stat.S_ISREG(info.st_mode):
        raise DataError(f"{str(path)!r}: not a regular file (a folder, device or pipe); a "
                        f"{path.suffix} log is read whole, so give a file")
    if info.st_size > MAX_LOG_BYTES:
        raise DataError(f"{str(path)!r}: {info.st_size / 2**30:.3g} GiB: accepted up to "
                        f"{MAX_LOG_BYTES // 2**30} GiB (split the log, or export fewer channels)")


def _pick(path: Path, heads: list[str], units: dict[str, str],
          own_units: list[str | None] | None = None) -> dict[str, tuple[int, float]]:
    """quantity -> (index into ``heads``, factor to SI) for the log's columns; a unit from
    ``units`` (--units), else the name's suffix, else ``own_units`` (an MDF channel's)."""
    header = [_split_header(c) for c in heads]
    picked: dict[str, tuple[int, float]] = {}
    for quantity, names in LOG_COLUMNS.items():
        for wanted in names:
            hits = [i for i, (base, _) in enumerate(header) if base == wanted]
            if hits:
                i = hits[0]
                own = (own_units[i] or None) if own_units else None
                unit = units.get(quantity) or header[i][1] or own
                if unit is None:
                    raise DataError(
                        f"{str(path)!r}: column {heads[i].strip()!r} has no unit; name it "
                        f"like {wanted}_{next(iter(LOG_UNITS[quantity]))} or pass --units "
                        f"{quantity}=UNIT ({', '.join(LOG_UNITS[quantity])})")
                if unit not in LOG_UNITS[quantity]:
                    raise DataError(f"{str(path)!r}: column {heads[i].strip()!r}: unit "
                                    f"{unit!r} is not one of {', '.join(LOG_UNITS[quantity])}")
                picked[quantity] = (i, LOG_UNITS[quantity][unit])
                break
    for quantity in ("t", "voltage", "force"):
        if quantity not in picked:
            raise DataError(f"{str(path)!r}: no {quantity} column among "
                            f"{[c.strip() for c in heads]}; accepted names: "
                            + ", ".join(LOG_COLUMNS[quantity]) + " (with a unit suffix)")
    return picked


def _csv_log(path: Path, units: dict[str, str]) -> dict[str, np.ndarray]:
    """The SI columns of a CSV log (read row by row)."""
    stream = csv_rows(path, DataError)
    first = next(stream, None)
    if first is None:
        raise DataError(f"{str(path)!r}: empty file; expected columns like t_s, voltage_V, "
                        "force_kN")
    heads = first[1]
    picked = _pick(path, heads, units)
    columns: dict[str, array[float]] = {q: array("d") for q in picked}
    for r, row in stream:
        for q, (i, factor) in picked.items():
            try:
                columns[q].append(float(row[i]) * factor)
            except (ValueError, IndexError, OverflowError):
                cell = row[i] if i < len(row) else "<missing>"
                raise DataError(f"{str(path)!r}, row {r}, column {heads[i].strip()!r}: not a "
                                f"number: {cell!r}") from None
    return {q: np.frombuffer(v, dtype=float).copy() for q, v in columns.items()}


def _mat_log(path: Path, units: dict[str, str]) -> dict[str, np.ndarray]:
    """The SI columns of a MATLAB log: one numeric vector per variable."""
    from scipy.io import loadmat

    try:
        data = loadmat(path, squeeze_me=True)
    except FileNotFoundError:
        raise DataError(f"{str(path)!r}: no such file") from None
    except NotImplementedError:  # scipy reads v4 to v7; v7.3 is HDF5
        raise DataError(f"{str(path)!r}: a MAT v7.3 (HDF5) file; save it with "
                        "save(..., '-v7') in MATLAB, or export CSV") from None
    except Exception as exc:  # scipy raises many kinds on a damaged file (MatReadError,
        # zlib.error on a truncated compressed variable, ValueError, OSError, ...)
        raise DataError(f"{str(path)!r}: not a readable MAT file "
                        f"({type(exc).__name__}: {exc})") from None
    heads = [k for k in data if not k.startswith("__")]
    picked = _pick(path, heads, units)
    out = {}
    for q, (i, factor) in picked.items():
        value = np.asarray(data[heads[i]])
        if value.dtype.kind not in "fiu" or value.ndim != 1:
            raise DataError(f"{str(path)!r}: variable {heads[i]!r} is a {value.dtype} array "
                            f"of shape {value.shape}; expected a numeric vector")
        out[q] = value.astype(float) * factor
    return out


def _open_mdf(mdf_class: Any, path: Path) -> tuple[Any, str]:
    """``(MDF(path), "")``, or ``(None, why)`` for a damaged file. asammdf raises many kinds
    of error on one, and then its half-made object's ``__del__`` raises again (an
    AttributeError printed as "Exception ignored in ..." after the clean error) and its
    temporary file is left open (a ResourceWarning): the object is collected here, with
    those silenced while it is."""
    import gc
    import sys

    problem = ""
    hook = sys.unraisablehook

    def quiet(unraisable: Any) -> None:  # its __del__'s error, its temporary file left open
        ours = "asammdf" in str(getattr(unraisable.object, "__module__", "")) or \
            "asammdf" in repr(unraisable.object) or \
            issubclass(unraisable.exc_type, ResourceWarning)
        if not ours:
            hook(unraisable)

    sys.unraisablehook = quiet
    try:
        try:
            return mdf_class(str(path)), ""
        except Exception as exc:  # noqa: BLE001 -- every kind is the same answer here
            problem = str(exc) or type(exc).__name__
        gc.collect()  # the half-made object, now, while its __del__ is silenced
    finally:
        sys.unraisablehook = hook
    return None, problem


def _mdf_log(path: Path, units: dict[str, str]) -> dict[str, np.ndarray]:
    """The SI columns of an MDF4 log (asammdf): the channels named like the CSV columns,
    their units from the name or the channel; time from the voltage channel's time stamps,
    the other channels interpolated linearly onto them where their rasters differ."""
    try:
        from asammdf import MDF
    except ImportError:
        raise DataError(f"{str(path)!r}: reading MDF4 needs asammdf: "
                        + install_hint("mdf")) from None
    mdf, problem = _open_mdf(MDF, path)
    if mdf is None:
        raise DataError(f"{str(path)!r}: not a readable MDF file ({problem})")
    try:
        names = [n for n in mdf.channels_db if n not in ("t", "time")]
        signals = [mdf.get(n) for n in names]
    finally:
        mdf.close()
    heads = ["t_s", *names]  # the time stamps are the t column, in seconds
    picked = _pick(path, heads, units,
                   own_units=[None, *[str(sig.unit or "") or None for sig in signals]])
    base = signals[picked["voltage"][0] - 1]
    t = np.asarray(base.timestamps, dtype=float)
    out = {"t": t * picked["t"][1]}
    for q, (i, factor) in picked.items():
        if q == "t":
            continue
        sig = signals[i - 1]
        values = np.asarray(sig.samples, dtype=float)
        stamps = np.asarray(sig.timestamps, dtype=float)
        if not np.array_equal(stamps, t):
            values = np.interp(t, stamps, values)
        out[q] = values * factor
    return out


def read_reference_csv(path: str | Path) -> Tabulated:
    """A reference from a CSV with columns ``t_s`` and ``reference_kN`` (or ``reference_N``).

    Raises :class:`DataError` naming the file, the row and the problem.
    """
    path = Path(path)
    stream = csv_rows(path, DataError)
    first = next(stream, None)
    if first is None:
        raise DataError(f"{str(path)!r}: empty file; expected columns t_s, reference_kN")
    header = [c.strip() for c in first[1]]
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
    times, values = array("d"), array("d")
    for line, row in stream:
        try:
            t_k, v_k = float(row[tcol]), float(row[col]) * scale
        except (ValueError, IndexError, OverflowError):
            raise DataError(f"{str(path)!r}, row {line}: not a number: {row}") from None
        if not (math.isfinite(t_k) and math.isfinite(v_k)):
            raise DataError(f"{str(path)!r}, row {line}: NaN or infinite value")
        times.append(t_k)
        values.append(v_k)
    t, v = np.frombuffer(times, dtype=float).copy(), np.frombuffer(values, dtype=float).copy()
    try:
        return Tabulated(times=t, values=v, source=str(path))
    except ScenarioError as exc:
        raise DataError(str(exc)) from None
