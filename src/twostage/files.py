"""Every write of the package, atomic; and the JSON and CSV texts it writes.

A file is written to a temporary name in its target folder, flushed to disk
and renamed over the target, so an interrupted run never leaves a
half-written file that looks complete. (Readers of logs and references:
:mod:`twostage.io`, which re-exports these.)
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import stat
import sys
from pathlib import Path
from typing import Any

import numpy as np

from .errors import TwostageError

#: The temporaries of :func:`atomic_write_bytes`: ``.NAME.XXXXXXXX.part``.
TEMPORARY = re.compile(r"^\..+\.[0-9a-f]{8}\.part$")


def _create_temporary(folder: Path, name: str, mode: int) -> tuple[int, str]:
    """A new, exclusively created ``.name.XXXXXXXX.part`` in ``folder``, opened for writing
    with ``mode`` (0o666 for a new file: the user's umask applies, as for any new file;
    ``tempfile.mkstemp`` would make every output 0600)."""
    for _ in range(100):
        tmp = folder / f".{name}.{secrets.token_hex(4)}.part"
        try:
            return os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, mode), str(tmp)
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary name for {name!r} in {str(folder)!r}")


def remove_temporaries(folder: str | Path) -> list[Path]:
    """Delete the temporaries an interrupted :func:`atomic_write_bytes` left in ``folder``
    (only names of the form ``.NAME.XXXXXXXX.part``); the paths removed."""
    folder = Path(folder)
    removed = []
    if folder.is_dir():
        for item in folder.iterdir():
            if TEMPORARY.match(item.name) and item.is_file() and not item.is_symlink():
                item.unlink(missing_ok=True)
                removed.append(item)
    return removed


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path``: atomically for a regular file, through for a special one.

    - ``"-"``: standard output.
    - A regular file (or none yet): a temporary beside it, flushed to disk and renamed over
      it, so an interrupted write never leaves a half-written file that looks complete. A
      file being replaced keeps its permissions; a new one gets those the user's umask gives.
    - A symbolic link is followed: its target is replaced, the link kept.
    - A FIFO, a terminal or another device (``/dev/stdout``, ``/dev/null``): written
      through, never replaced by a regular file.
    """
    if str(path) == "-":
        binary = getattr(sys.stdout, "buffer", None)
        if binary is not None:
            sys.stdout.flush()
            binary.write(data)
            binary.flush()
        else:  # a text-only stream (a notebook's, a test's)
            sys.stdout.write(data.decode("utf-8", "replace"))
        return Path("-")
    path = Path(path)
    try:
        target = Path(os.path.realpath(path)) if path.is_symlink() else path
        try:
            st = os.stat(target)
        except FileNotFoundError:
            st = None
        if st is not None and stat.S_ISDIR(st.st_mode):
            raise TwostageError(f"cannot write {str(path)!r}: it is a folder")
        if st is not None and not stat.S_ISREG(st.st_mode):  # a FIFO, a device ...
            with open(target, "wb") as fh:
                fh.write(data)
            return path
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = _create_temporary(target.parent, target.name,
                                    0o666 if st is None else stat.S_IMODE(st.st_mode))
        if st is not None:
            os.fchmod(fd, stat.S_IMODE(st.st_mode))  # the mode it had, whatever the umask
    except OSError as exc:
        raise TwostageError(f"cannot write {str(path)!r}: {exc.strerror}"
                            f"{os_error_why(exc)}") from None
    except ValueError as exc:  # a NUL byte in the name
        raise TwostageError(f"cannot write {str(path)!r}: {exc}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:  # a full disk, `ulimit -f`: nothing is left, the error names it
        Path(tmp).unlink(missing_ok=True)
        raise TwostageError(f"cannot write {str(path)!r}: {exc.strerror or exc}"
                            f"{os_error_why(exc)}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def os_error_why(exc: OSError) -> str:
    """What an errno means for the user, when it is a resource limit."""
    import errno

    return {errno.ENOSPC: " (the disk is full)", errno.EFBIG: " (a file-size limit: ulimit -f)",
            errno.EDQUOT: " (the disk quota is used up)",
            errno.EROFS: " (a read-only file system)"}.get(exc.errno or 0, "")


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


#: Recognised log columns: quantity -> accepted base names, most preferred first (a real
#: rig's measured stack voltage and load cell before commands or simulated truth).
