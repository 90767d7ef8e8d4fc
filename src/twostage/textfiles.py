"""Reading the user's text files: every failure one error naming the file and, where it can,
the line -- unreadable, too large, not UTF-8, not TOML, nested too deeply, too many rows.

:func:`read_text` and :func:`parse_toml` serve the configuration and the sweep
specification; :func:`csv_rows` streams a CSV file row by row (bench logs and reference
files are read without holding their text twice in memory), up to :data:`MAX_CSV_ROWS`.
"""

from __future__ import annotations

import csv
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .errors import TwostageError

#: The largest configuration or specification file read [bytes].
MAX_TEXT_BYTES = 16 * 2**20
#: The most data rows read from one CSV file (a bench log or a reference): 2e6 rows is
#: 33 minutes at 1 kHz, and as many samples as the longest run (docs/limits.md).
MAX_CSV_ROWS = 2_000_000


def _not_utf8(path: Path, data: bytes, exc: UnicodeDecodeError) -> str:
    line = data[:exc.start].count(b"\n") + 1
    return (f"{str(path)!r}, line {line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at "
            f"offset {exc.start}); save the file as UTF-8")


def read_text(path: str | Path, error: type[TwostageError]) -> str:
    """The file's text (UTF-8), at most :data:`MAX_TEXT_BYTES`; ``error`` otherwise."""
    path = Path(path)
    too_large = (f"{str(path)!r}: larger than {MAX_TEXT_BYTES // 2**20} MiB, too large for a "
                 f"configuration: accepted up to {MAX_TEXT_BYTES // 2**20} MiB")
    try:
        # Read at most one byte past the limit whatever the file claims: a device
        # (/dev/zero), a pipe (/dev/stdin fed by `yes`) or a growing file has no size
        # up front, and its st_size of 0 must not let it be read whole.
        with open(path, "rb") as fh:
            data = fh.read(MAX_TEXT_BYTES + 1)
    except OSError as exc:
        raise error(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    except ValueError as exc:  # a NUL byte in the name
        raise error(f"{str(path)!r}: cannot read: {exc}") from None
    if len(data) > MAX_TEXT_BYTES:
        raise error(too_large)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(_not_utf8(path, data, exc)) from None


def parse_toml(text: str, source: str, error: type[TwostageError]) -> dict[str, Any]:
    """The TOML document ``text`` (from ``source``); ``error`` naming the line otherwise."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{source}: not valid TOML: {exc}") from None
    except RecursionError:
        raise error(f"{source}: not valid TOML here: arrays or tables nested too deeply") \
            from None


def csv_rows(path: str | Path, error: type[TwostageError]) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of every non-empty row of a CSV file, header included, streamed.

    Raises ``error`` naming the file (and the line) when it cannot be read, is not UTF-8,
    or has more than :data:`MAX_CSV_ROWS` data rows.
    """
    path = Path(path)
    try:
        fh = open(path, encoding="utf-8", newline="")
    except OSError as exc:
        raise error(f"{str(path)!r}: cannot read: {exc.strerror}") from None
    except ValueError as exc:  # a NUL byte in the name
        raise error(f"{str(path)!r}: cannot read: {exc}") from None
    line = 0
    with fh:
        reader = csv.reader(fh)
        count = 0
        while True:
            try:
                row = next(reader)
            except StopIteration:
                return
            except UnicodeDecodeError as exc:
                raise error(f"{str(path)!r}, line {reader.line_num + 1}: not UTF-8 text "
                            f"(byte 0x{exc.object[exc.start]:02x}); save the file as UTF-8") \
                    from None
            except csv.Error as exc:
                raise error(f"{str(path)!r}, line {reader.line_num}: not CSV: {exc}") from None
            line = reader.line_num
            if not row or not any(c.strip() for c in row):
                continue
            count += 1
            if count > MAX_CSV_ROWS + 1:
                raise error(f"{str(path)!r}: more than {MAX_CSV_ROWS} rows: accepted up to "
                            f"{MAX_CSV_ROWS} (split the log, or resample it)")
            yield line, row
