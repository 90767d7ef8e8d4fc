"""The job engine: work in chunks written as Parquet parts, resumable, on any backend.

Domain-free: a :class:`Job` says how many rows there are, how to make and run a chunk
of them, and how to turn rows into a table; :func:`run_job` does the rest, for a sweep
(:class:`twostage.sweep.run.SweepJob`), a robustness study
(:class:`twostage.robust.study.StudyJob`) and their worst-case searches alike.

- **Parts.** Each finished chunk is written as its own Parquet file under ``DIR/parts/``
  -- to a temporary name, then renamed -- so a job killed at any moment leaves only whole
  chunks.
- **Resume.** :func:`run_job` reads the finished parts first and schedules only the
  missing ids, so a restarted job repeats nothing and loses nothing; when every id is
  present it writes ``DIR/<final_name>`` (sorted by id) and checks that it holds exactly
  the job's ids.
- **Folder.** Locked against a second writer and fingerprinted (:class:`JobFolder`).
- **Backends.** ``"local"`` (a process pool of ``workers``, :func:`worker_pool`; 1 runs
  in this process) and ``"dask"`` (``dask.distributed``: a scheduler address, or a local
  cluster of ``workers``). Workers exit with the process that started them.
"""

from __future__ import annotations

import itertools
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import CancelledError, ProcessPoolExecutor
from pathlib import Path
from typing import Any, Protocol

from .._version import install_hint
from ..errors import Range, ScenarioError, TwostageError, check_range
from .folder import JobFolder


def write_parquet(table: Any, path: Path) -> None:
    """Parquet through the project's one atomic writer (temp file, fsync, rename)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from ..files import atomic_write_bytes

    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    atomic_write_bytes(path, sink.getvalue().to_pybytes())


def read_table(path: Path, columns: list[str] | None = None) -> Any:
    """The Parquet file ``path`` as a pyarrow Table; a damaged or truncated file (a disk
    that filled, a copy cut short) is a :class:`~twostage.errors.ScenarioError` naming it,
    not pyarrow's traceback."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowException, OSError) as exc:
        raise ScenarioError(f"{str(path)!r}: not a readable Parquet file ({exc}); remove it "
                            "and run again: what it held is computed again") from None


def finished_ids(out: Path) -> set[int]:
    """Ids already in the finished parts of ``out``."""
    done: set[int] = set()
    for part in sorted((out / "parts").glob("part-*.parquet")):
        done.update(int(i) for i in read_table(part, columns=["id"]).column("id").to_pylist())
    return done


class Progress:
    """A progress bar on stderr (tqdm): done / total, the rate, elapsed time and the ETA;
    a resumed run starts at the ids already done. The bar appears with the first finished
    chunk, so a run refused before any (a scheduler that does not answer) prints its error
    alone."""

    def __init__(self, total: int, done: int, stream: Any = None, label: str = "sweep") -> None:
        self.total, self.done, self.label = total, done, label
        self.stream = stream if stream is not None else sys.stderr
        self.bar: Any = None

    def update(self, n: int) -> None:
        """``n`` more scenarios done."""
        if self.bar is None:
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, initial=self.done, desc=f"[{self.label}]",
                            unit=" runs", file=self.stream, mininterval=0.5,
                            dynamic_ncols=True, leave=True)
        self.bar.update(n)
        if self.bar.n >= self.total:
            self.bar.close()


def windowed(chunks: Iterator[list[Any]], submit: Callable[[list[Any]], Any],
              wait_some: Callable[[set[Any]], tuple[set[Any], set[Any]]], window: int,
              store: Callable[[list[dict[str, Any]]], None]) -> None:
    """Run ``chunks`` through ``submit`` with at most ``window`` in flight, storing each
    result as it finishes (``wait_some``: the finished futures and the rest; a local
    pool's or Dask's), so that a large sweep's chunks are made as they are needed."""
    pending: set[Any] = set()
    for c in chunks:
        pending.add(submit(c))
        if len(pending) >= window:
            finished, pending = wait_some(pending)
            for f in finished:
                store(f.result())
    while pending:
        finished, pending = wait_some(pending)
        for f in finished:
            store(f.result())


def dask_client(scheduler: str | None, workers: int) -> tuple[Any, Any]:
    """A Dask client: to ``scheduler``, or to a local cluster of ``workers``; a
    :class:`ScenarioError` naming the address when it cannot be reached."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise ScenarioError(f"--dask and --scheduler need dask.distributed ({exc.name} is "
                            f"missing): {install_hint('dask')}") from None

    if scheduler is None:
        # the dashboard on a free port: dashboard_address=None does not turn it off, and a
        # second cluster on 8787 warns and moves (dask/distributed#8136); ":0" is what
        # distributed's own tests use
        cluster = LocalCluster(n_workers=max(workers, 1), threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        return Client(cluster), cluster
    from distributed.comm.addressing import get_address_host_port

    try:
        get_address_host_port(scheduler)
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"--scheduler {scheduler!r}: not a scheduler address ({exc}); "
                            "expected tcp://HOST:PORT, e.g. tcp://10.0.0.5:8786") from None
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT), None
    except (OSError, TimeoutError) as exc:
        raise ScenarioError(f"--scheduler {scheduler!r}: no Dask scheduler answered within "
                            f"{SCHEDULER_TIMEOUT:g} s ({type(exc).__name__}: {exc}); check that "
                            "it runs ('dask scheduler'), the host and port, and the firewall") \
            from None
    except Exception as exc:  # something answered, but not in Dask's protocol
        text = str(exc)
        text = text if len(text) <= 120 else text[:117] + "..."
        raise ScenarioError(f"--scheduler {scheduler!r}: what answered there is not a Dask "
                            f"scheduler ({type(exc).__name__}: {text}); check the host and "
                            "port ('dask scheduler' prints its address)") from None


#: How long to wait for a Dask scheduler to answer [s].
SCHEDULER_TIMEOUT = 10.0


def exit_with_parent(parent: int) -> None:
    """In a worker process: exit as soon as the process that started it (``parent``) dies.

    A killed sweep (``kill -9``) must not leave its workers -- and through them the
    resource tracker -- running. On Linux the kernel sends SIGKILL at the parent's death
    (``prctl(PR_SET_PDEATHSIG)``); elsewhere, and for the parent that died before this
    ran, a daemon thread checks the parent every 0.5 s.
    """
    import signal
    import threading

    # a forked worker inherits the command's SIGTERM-as-interrupt handler (cli.main): a
    # worker is ended by SIGTERM at once, as the pool expects
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # not Linux: the thread below does it
        pass

    def watch() -> None:
        while True:
            if os.getppid() != parent:
                os._exit(1)
            time.sleep(0.5)

    if os.getppid() != parent:
        os._exit(1)
    threading.Thread(target=watch, name="twostage-exit-with-parent", daemon=True).start()


class Job(Protocol):
    """Work the engine runs: ``size`` rows with ids 0 .. size - 1, made and run in chunks.

    A sweep (:class:`SweepJob`) and a robustness study
    (:class:`twostage.robust.study.StudyJob`) are both jobs: the same parts, resume and
    SIGKILL guarantees. A job must pickle (it travels to worker processes).
    """

    @property
    def size(self) -> int:
        """How many rows."""

    @property
    def chunk_limit(self) -> int:
        """The most rows per chunk."""

    def record(self) -> dict[str, Any]:
        """What the folder's fingerprint is taken of."""

    def items(self, ids: Iterator[int]) -> Iterator[Any]:
        """The work items of ``ids``, made one at a time, each with an ``id``."""

    def run(self, chunk: Sequence[Any]) -> list[dict[str, Any]]:
        """The rows of a chunk of items (what a worker runs)."""

    def table(self, rows: list[dict[str, Any]]) -> Any:
        """The rows as a pyarrow Table, sorted by id."""


def run_chunk_of(job: Job, chunk: Sequence[Any]) -> list[dict[str, Any]]:
    """A worker's call (a module-level function: it pickles)."""
    return job.run(chunk)



def run_job(job: Job, out: str | Path, *, backend: str = "local", workers: int = 1,
            scheduler: str | None = None, chunk: int | None = None, progress: bool = True,
            stop_after: int | None = None, final_name: str = "results.parquet",
            label: str = "sweep", then: Callable[[Path], None] | None = None) -> Path:
    """Run (or resume) ``job`` into ``out`` (locked and fingerprinted, :class:`JobFolder`);
    returns ``out/final_name``, written once every id is present. ``then(final)`` runs
    after that, still holding the folder's lock (a study's summary and report).

    Parameters
    ----------
    job : Job
        The work (:class:`Job`).
    out : str or Path
        The folder (resumed when it holds finished parts of the same job).
    backend : str
        ``"local"`` or ``"dask"``.
    workers : int
        Processes (local) or Dask workers.
    scheduler : str, optional
        A Dask scheduler's address.
    chunk : int, optional
        Rows per part (default: the job's limit, or fewer to spread over the workers).
    progress : bool
        A progress line on stderr.
    stop_after : int, optional
        Stop after that many chunks (for tests: an interruption).
    final_name : str
        The merged table's file name.
    label : str
        The progress line's label.
    then : callable, optional
        Called with the final table's path, the lock still held.
    """
    check_range("workers", workers, Range(1, None, integer=True))
    out = Path(out)
    with JobFolder(out, job.record()):
        final = _run_locked(job, out, backend=backend, workers=workers, scheduler=scheduler,
                            chunk=chunk, progress=progress, stop_after=stop_after,
                            final_name=final_name, label=label)
        if then is not None and final.exists():
            then(final)
        return final


def _run_locked(job: Job, out: Path, *, backend: str, workers: int, scheduler: str | None,
                chunk: int | None, progress: bool, stop_after: int | None, final_name: str,
                label: str) -> Path:
    """:func:`run_job` inside its locked, fingerprinted folder."""
    total = job.size
    done = finished_ids(out)
    size = chunk or max(1, min(job.chunk_limit, math.ceil(total / (4 * max(workers, 1)))))
    bar = Progress(total, len(done), label=label) if progress else None

    def store(rows: list[dict[str, Any]]) -> None:
        ids = [r["id"] for r in rows]
        write_parquet(job.table(rows), out / "parts" / f"part-{min(ids):09d}-{max(ids):09d}"
                                                         ".parquet")
        if bar is not None:
            bar.update(len(rows))

    def chunks() -> Iterator[list[Any]]:
        """The missing items, made chunk by chunk (a large job never sits in memory)."""
        todo = job.items(i for i in range(total) if i not in done)
        made = 0
        while stop_after is None or made < stop_after:
            batch = list(itertools.islice(todo, size))
            if not batch:
                return
            made += 1
            yield batch

    if backend == "dask" or workers > 1:
        one_blas_thread()
    window = 2 * max(workers, 1)  #: chunks in flight at once
    if backend == "local":
        if workers <= 1:
            for c in chunks():
                store(job.run(c))
        else:
            with worker_pool(workers) as pool:
                from concurrent.futures import FIRST_COMPLETED, wait

                windowed(chunks(), lambda c: pool.submit(run_chunk_of, job, c),
                          lambda fs: wait(fs, return_when=FIRST_COMPLETED), window, store)
    elif backend == "dask":
        import logging

        # the client's own reconnect errors (a logged traceback when the scheduler is
        # gone, from its thread): the loss is reported below, in one line
        client_log = logging.getLogger("distributed.client")
        level = client_log.level
        client, cluster = dask_client(scheduler, workers)
        client_log.setLevel(logging.CRITICAL)
        try:
            from dask.distributed import wait as dask_wait

            def dask_some(fs: set[Any]) -> tuple[set[Any], set[Any]]:
                result = dask_wait(list(fs), return_when="FIRST_COMPLETED")
                return set(result.done), set(result.not_done)

            try:
                windowed(chunks(), lambda c: client.submit(run_chunk_of, job, c, pure=False),
                          dask_some, window, store)
            except (CancelledError, OSError, TimeoutError) as exc:  # the scheduler went away
                where = scheduler or "the local cluster"
                words = " ".join(str(exc).split())[:160] or "its futures were cancelled"
                raise ScenarioError(
                    f"the Dask scheduler ({where}) stopped answering during the run "
                    f"({type(exc).__name__}: {words}); the {len(finished_ids(out))} rows "
                    "written are kept: run the same command again to resume") from None
        finally:
            import contextlib

            with contextlib.suppress(Exception):  # a scheduler that is gone cannot be told
                client.close(timeout=5)
            if cluster is not None:
                cluster.close()
            client_log.setLevel(level)
    else:
        raise ScenarioError(f"backend = {backend!r}: accepted 'local', 'dask'")
    final = out / final_name
    present = finished_ids(out)
    expected = set(range(total))
    if present == expected:
        import pyarrow as pa

        tables = [read_table(p) for p in sorted((out / "parts").glob("part-*.parquet"))]
        table = pa.concat_tables(tables).sort_by("id")
        ids = table.column("id").to_pylist()
        if len(ids) != len(set(ids)) or set(ids) != expected:
            raise TwostageError(f"{out}: the parts hold {len(ids)} rows for {len(expected)} "
                                "ids: a part was written twice")
        write_parquet(table, final)
    return final


def one_blas_thread() -> None:
    """One BLAS thread per worker process (read by the processes started after): with
    several, their thread pools fight over the cores (measured here: 2 processes 0.9x
    one, against 1.3x with this)."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def worker_pool(workers: int, *, fork: bool = False) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes that exit with this one.

    By default they are spawned: fresh interpreters, each importing what its jobs need
    (about a second of CPU each here, ``benchmarks/run.py``), with one BLAS thread each
    (set in the environment they start from). With ``fork``, on Linux, they are copies of
    this process, started in milliseconds with everything it imported, and with its BLAS
    threads (a design wakes none of them: ``tests/test_linear.py``):
    for a caller whose jobs are its own functions and data (``twostage reproduce``).
    Elsewhere ``fork`` is ignored (macOS's system libraries are not fork-safe; Windows
    cannot fork).

    Parameters
    ----------
    workers : int
        The processes.
    fork : bool
        Fork them (Linux) instead of spawning fresh interpreters.
    """
    import multiprocessing

    one_blas_thread()
    # spawn: fresh interpreters that read the thread limits set before at import
    method = "fork" if fork and sys.platform.startswith("linux") else "spawn"
    context = multiprocessing.get_context(method)
    return WorkerPool(max_workers=workers, mp_context=context,
                      initializer=exit_with_parent, initargs=(os.getpid(),))


class WorkerPool(ProcessPoolExecutor):
    """A process pool that, left by an exception (an interrupt, SIGTERM, an error), stops
    at once: the queued chunks cancelled and the workers ended, instead of
    ``ProcessPoolExecutor``'s wait for every submitted chunk (40-50 s of a robustness
    study after Ctrl-C, measured). What they had not returned is not written, so a
    resume recomputes it; normally left, it waits as usual."""

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> bool | None:
        if exc_type is None:
            return super().__exit__(exc_type, exc, tb)
        processes = list((getattr(self, "_processes", None) or {}).values())
        self.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(timeout=5)
        return None
