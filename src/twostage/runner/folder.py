"""A job's results folder: which job it belongs to, and who is writing it.

Domain-free (a sweep, a robustness study and ``reproduce``'s parts share it).

- **Fingerprint.** The first run writes ``DIR/sweep.json``: the specification as plain
  data, the engine and the package version, with their SHA-256. A later run into the
  same folder -- a resume -- must present the same fingerprint; a different
  specification (another range, sample count, swept key, seed ...), engine or version is
  refused, naming what changed, so results of two sweeps are never mixed. Parts without
  a ``sweep.json`` (a folder of something else) are refused too.
- **Lock.** While a job runs it holds an exclusive ``flock`` on ``DIR/.lock`` (which
  also names its process id, host and start time, for the message a second writer
  gets); a second writer is refused. The kernel releases the lock of a run that died
  (killed, crashed), so taking it over is the same atomic ``flock``: two runs that find
  one stale lock at the same instant cannot both take it (:class:`FolderLock`).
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


class FolderLock:
    """An exclusive lock on a results folder while a job writes it (a context manager).

    ``flock(LOCK_EX | LOCK_NB)`` on ``DIR/.lock``: refused at once, naming the holder,
    while another process holds it; the kernel drops the lock of a process that died, so
    a stale lock needs no guess about pids and no takeover race. On exit the file is
    removed, then the lock dropped; a process that opened the old file meanwhile sees
    that the path no longer names what it locked, and tries again.

    Parameters
    ----------
    folder : path
        The results folder (made if missing).
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        import fcntl

        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / LOCK
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "start": start_time(os.getpid())}
        for _ in range(100):
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                held = _holder(fd)
                os.close(fd)
                raise ScenarioError(
                    f"{str(self.folder)!r} is being written by another twostage run ({held}): "
                    "wait for it to finish, or use another --out") from None
            try:
                same = os.fstat(fd).st_ino == os.stat(path).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # released (removed) between our open and our lock: again
                os.close(fd)
                continue
            os.ftruncate(fd, 0)
            os.write(fd, json.dumps(me).encode("utf-8"))
            self._fd = fd
            return self
        raise ScenarioError(f"{str(self.folder)!r}: cannot lock it ({path} keeps changing)")

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            (self.folder / LOCK).unlink(missing_ok=True)
            os.close(self._fd)  # drops the lock
            self._fd = None


def _holder(fd: int) -> str:
    """Who holds the lock, as its file says (``process 123 on host 'a'``)."""
    try:
        held = json.loads(os.pread(fd, 4096, 0).decode("utf-8"))
        return f"process {int(held['pid'])} on host {str(held['host'])!r}"
    except (OSError, ValueError, KeyError, TypeError):
        return "a process that is starting"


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
        self._folder_lock = FolderLock(self.out)
        self._folder_lock.__enter__()
        self._locked = True

    def _unlock(self) -> None:
        if self._locked:
            self._folder_lock.__exit__(None, None, None)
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
