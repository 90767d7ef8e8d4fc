"""The job engine, domain-free: chunks of rows as Parquet parts, a locked and
fingerprinted folder, resume, a local process pool or Dask (:mod:`.engine`,
:mod:`.folder`)."""

from .engine import (
    Job,
    Progress,
    finished_ids,
    one_blas_thread,
    run_chunk_of,
    run_job,
    worker_pool,
    write_parquet,
)
from .folder import JobFolder, differences, fingerprint

__all__ = ["Job", "JobFolder", "Progress", "differences", "finished_ids", "fingerprint",
           "one_blas_thread", "run_chunk_of", "run_job", "worker_pool", "write_parquet"]
