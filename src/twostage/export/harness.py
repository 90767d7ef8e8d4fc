"""Build an exported C module and call it from Python (for verification and benchmarks).

:func:`find_compiler` finds the system C compiler (``$CC``, ``cc``, ``gcc``, ``clang``);
:func:`build_shared` compiles ``twostage_mpc.c`` with the strict flags of the tests into a
shared library; :class:`CController` calls it through :mod:`ctypes` with the Python
controller's signature (``step(x_meas, r_preview_N)``, the reference in newtons), so the
two can be run in lockstep.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from ..errors import TwostageError

STRICT = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")


def find_compiler() -> str | None:
    """The C compiler to use, or None when the machine has none."""
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return shutil.which(name)
    return None


def compile_c(sources: Sequence[Path], output: Path, *, flags: Sequence[str] = (),
              shared: bool = False) -> Path:
    """Compile ``sources`` with :data:`STRICT` flags; raises with the compiler's output."""
    cc = find_compiler()
    if cc is None:
        raise TwostageError("no C compiler found (set CC, or install cc/gcc/clang)")
    cmd = [cc, *STRICT, "-O2", *flags, *(["-shared", "-fPIC"] if shared else []),
           *[str(s) for s in sources], "-lm", "-o", str(output)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 or proc.stderr.strip():
        raise TwostageError(f"{' '.join(cmd)} failed or warned:\n{proc.stderr}")
    return output


def build_shared(folder: Path, *, flags: Sequence[str] = ()) -> Path:
    """``folder/libtsmpc.so`` from ``folder/twostage_mpc.c`` (extra compiler ``flags``)."""
    return compile_c([folder / "twostage_mpc.c"], folder / "libtsmpc.so", flags=flags,
                     shared=True)


class CController:
    """The exported controller, loaded with ctypes, with the Python controller's ``step``.

    Parameters
    ----------
    library
        the shared library from :func:`build_shared`
    horizon
        N of the export
    """

    measurement = "state"  #: step() takes the state estimate X_k (twostage.Controller)

    def __init__(self, library: Path, horizon: int) -> None:
        self.lib = ctypes.CDLL(str(library))
        self.lib.tsmpc_init.argtypes = [ctypes.c_void_p, ctypes.c_double]
        self.lib.tsmpc_init.restype = None
        dbl_p = ctypes.POINTER(ctypes.c_double)
        self.lib.tsmpc_step.argtypes = [ctypes.c_void_p, dbl_p, dbl_p, dbl_p]
        self.lib.tsmpc_step.restype = ctypes.c_int
        self.lib.tsmpc_state_size.argtypes = []
        self.lib.tsmpc_state_size.restype = ctypes.c_ulong
        self.horizon = horizon
        #: sizeof(tsmpc_state), as the library reports it [bytes]
        self.state_size = int(self.lib.tsmpc_state_size())
        self._state = ctypes.create_string_buffer(self.state_size)
        self._y = (ctypes.c_double * 2)()
        self._r = (ctypes.c_double * horizon)()
        self._u = ctypes.c_double()
        self.status = 0
        self.disturbance = None
        self.reset()

    def reset(self, u_initial: float = 0.0) -> None:
        """``tsmpc_init``."""
        self.lib.tsmpc_init(self._state, float(u_initial))

    def step(self, x_meas: Sequence[float], r_preview: Sequence[float]) -> float:
        """``tsmpc_step`` with the reference converted from N to kN; the status is kept."""
        self._y[0], self._y[1] = float(x_meas[0]), float(x_meas[1])
        for i, r in enumerate(r_preview):
            self._r[i] = float(r) / 1e3
        self.status = self.lib.tsmpc_step(self._state, self._y, self._r, ctypes.byref(self._u))
        return float(self._u.value)
