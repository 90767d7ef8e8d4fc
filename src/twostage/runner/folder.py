"""A job's results folder: which job it belongs to, and who is writing it.

Domain-free (a sweep, a robustness study and ``reproduce``'s parts share it).

- **Fingerprint.** The first run writes ``DIR/sweep.json``: the specification as plain
  data, the engine and the package version, with their SHA-256. A later run into the
  same folder -- a resume -- must present the same fingerprint; a different
  specification (another range, sample count, swept key, seed ...), engine or version is
  refused, naming what changed, so results of two sweeps are never mixed. Parts without
  a ``sweep.json`` (a folder of something else) are refused too.
- **Lock.** While a sweep runs, ``DIR/.lock`` holds its process id, host and start
  time; a second writer is refused. The lock of a run that died (killed, crashed) is
  recognised -- its process is gone, or another process now has its id -- and taken over.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
from pathlib import Path
from typing import Any

from ..errors import ScenarioError

RECORD = "sweep.json"  #: the fingerprint file
LOCK = ".lock"  #: the lock file


def fingerprint(record: dict[str, Any]) -> str:
    """SHA-256 of a record's canonical JSON."""
    return hashlib.sha256(json.dumps(record, sort_keys=True).encode("utf-8")).hexdigest()


def _keyed(data: Any) -> Any:
    """Dicts as they are; a list of axes as a dict by their key (so a diff names the axis)."""
    if isinstance(data, list) and data and all(isinstance(v, dict) and "key" in v for v in data):
        return {str(v["key"]): v for v in data}
    return data


def differences(old: dict[str, Any], new: dict[str, Any], most: int = 4) -> list[str]:
    """What changed from ``old`` to ``new``: ``"key: old -> new"``, ``"key: added"`` or
    ``"key: removed"`` at the highest level that differs."""
    found: list[str] = []

    def walk(a: Any, b: Any, where: str) -> None:
        a, b = _keyed(a), _keyed(b)
        if isinstance(a, dict) and isinstance(b, dict):
            for key in sorted(set(a) | set(b), key=str):
                path = f"{where}.{key}" if where else str(key)
                if key not in a:
                    found.append(f"{path}: added")
                elif key not in b:
                    found.append(f"{path}: removed")
                else:
                    walk(a[key], b[key], path)
        elif a != b:
            found.append(f"{where}: {a!r} -> {b!r}")

    walk(old, new, "")
    return found[:most] + ([f"and {len(found) - most} more"] if len(found) > most else [])


def start_time(pid: int) -> str | None:
    """The process's start time in clock ticks since boot (Linux), to tell a reused pid."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


class JobFolder:
    """The results folder of one run of a job: locked and checked on entry.

    Use as a context manager; on entry the folder is created, locked against a second
    writer, checked against (or stamped with) the specification's fingerprint, and rid
    of the temporaries an interrupted write left; on exit the lock is released.

    Parameters
    ----------
    out
        the folder
    record
        what the run is (:func:`twostage.sweep.folder.spec_record` for a sweep; any
        JSON-able dict whose fingerprint identifies the job)
    """

    def __init__(self, out: str | Path, record: dict[str, Any]) -> None:
        self.out = Path(out)
        self.record = record
        self._locked = False

    def __enter__(self) -> JobFolder:
        (self.out / "parts").mkdir(parents=True, exist_ok=True)
        self._lock()
        try:
            self._check_fingerprint()
            for stale in (self.out / "parts").glob(".part-*"):  # an interrupted write's
                stale.unlink()
        except BaseException:
            self._unlock()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._unlock()

    # --- the lock ------------------------------------------------------------------
    def _lock(self) -> None:
        path = self.out / LOCK
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "start": start_time(os.getpid())}
        for _ in range(2):
            try:
                fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
            except FileExistsError:
                self._take_over_if_stale(path)
                continue
            with os.fdopen(fd, "w") as fh:
                json.dump(me, fh)
            self._locked = True
            return
        raise ScenarioError(f"{str(self.out)!r}: cannot lock it ({path} keeps appearing)")

    def _take_over_if_stale(self, path: Path) -> None:
        try:
            held = json.loads(path.read_text())
            pid, host, start = int(held["pid"]), str(held["host"]), held.get("start")
        except (OSError, ValueError, KeyError, TypeError):
            path.unlink(missing_ok=True)  # unreadable: a run died while writing it
            return
        if host != socket.gethostname():
            raise ScenarioError(
                f"{str(self.out)!r} is locked by process {pid} on host {host!r}: another sweep "
                f"may be writing it; if that run is dead, remove {path}")
        if _alive(pid) and (start is None or start_time(pid) in (None, start)):
            raise ScenarioError(
                f"{str(self.out)!r} is being written by another sweep (process {pid}): wait for "
                "it to finish, or use another --out")
        path.unlink(missing_ok=True)  # its process is gone: a stale lock

    def _unlock(self) -> None:
        if self._locked:
            (self.out / LOCK).unlink(missing_ok=True)
            self._locked = False

    # --- the fingerprint -------------------------------------------------------------
    def _check_fingerprint(self) -> None:
        from ..files import write_json

        path = self.out / RECORD
        mine = fingerprint(self.record)
        if not path.exists():
            if any((self.out / "parts").glob("part-*.parquet")):
                raise ScenarioError(
                    f"{str(self.out)!r} holds results without {RECORD} (another program's, or "
                    "an older twostage's): they cannot be told apart from this sweep's; use "
                    "another --out")
            write_json(path, {**self.record, "fingerprint": mine})
            return
        try:
            stored = json.loads(path.read_text(encoding="utf-8"))
            theirs = stored.pop("fingerprint")
        except (OSError, ValueError, KeyError, AttributeError) as exc:
            raise ScenarioError(f"{str(path)!r} is damaged ({exc}): its results cannot be "
                                "matched to a specification; use another --out") from None
        if theirs != mine and not any((self.out / "parts").glob("part-*.parquet")):
            write_json(path, {**self.record, "fingerprint": mine})  # no results to mix yet
            return
        if theirs != mine:
            changes = differences(stored, self.record)
            raise ScenarioError(
                f"{str(self.out)!r} holds another sweep's results: its specification differs "
                f"from this one ({'; '.join(changes)}); resume with the same specification, "
                "or use another --out")
