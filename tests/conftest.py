"""Shared fixtures. Each tolerance in the tests is named where it is used, with its reason."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

import twostage as ts

#: The address-space cap of the held-out campaign's cases [bytes] (issue 31's "done when").
MEMORY_CAP = 8 * 2**30


@pytest.fixture(scope="module")
def memory_cap() -> Any:
    """RLIMIT_AS at :data:`MEMORY_CAP` for one module's tests (``pytestmark =
    pytest.mark.usefixtures("memory_cap")``): a regression that allocates without bound
    fails there with a MemoryError instead of taking the machine. The soft limit only,
    restored after the module (the sanitizer tests need more address space)."""
    import resource

    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    cap = MEMORY_CAP if hard == resource.RLIM_INFINITY else min(MEMORY_CAP, hard)
    resource.setrlimit(resource.RLIMIT_AS, (cap, hard))
    yield
    resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture(scope="session")
def file_size_limit() -> Any:
    """``with file_size_limit(n):`` -- RLIMIT_FSIZE at ``n`` bytes (``ulimit -f``) inside the
    block, restored after; a write past it fails with EFBIG (Python ignores SIGXFSZ)."""
    import contextlib
    import resource

    @contextlib.contextmanager
    def cap(limit: int) -> Any:
        soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
        try:
            yield
        finally:
            resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))

    return cap


@pytest.fixture
def rig() -> ts.RigParams:
    """The default rig (Table 1 and docs/parameters.md)."""
    return ts.RigParams()


@pytest.fixture
def linear_rig() -> ts.RigParams:
    """The default rig with the exact linear plant (noise-free, ideal amplifier)."""
    return ts.RigParams().replace_dotted({"simulation.plant": "linear"})


@pytest.fixture(scope="session")
def reproduction(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """One real ``twostage reproduce`` (a subprocess, the command's smoke test), shared by
    every test that reads the report: (its output folder, its stderr). In the heavy tier;
    under pytest-xdist the other worker runs other tests meanwhile."""
    out = tmp_path_factory.mktemp("reproduce") / "report"
    proc = subprocess.run([sys.executable, "-m", "twostage.cli", "reproduce", "--out", str(out)],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    return out, proc.stderr
