"""The ``twostage`` command: parse, build the configuration, call the library, save.

The package: :mod:`.common` (the configuration loader, the writer, errors in the options'
terms), :mod:`.simulate`, :mod:`.commands` (the other commands) and :mod:`.parser`.

Thin by design: one place loads the configuration (:func:`load_rig`), one loop writes
the files (:func:`write_files`), and values are checked by the library alone -- an
error about a parameter that an option set is told in the option's terms
(``--hold-s = nan ...`` for the library's ``hold_time``), from the library's own
range (:attr:`twostage.errors.TwostageError.accepted`). Options that do not apply
to the chosen scenario or controller are refused.

The scheme, the same in every command: ``--config FILE.toml``; ``--out DIR``, a folder
of results; ``--controller NAME`` (names of :mod:`twostage.control.catalog`); units as
suffixes (``--duration-s``, ``--freq-hz``, ``--hold-s``, ``--gap-mm``, ``--target-force-kN``).
Every option name an earlier release documented is still accepted (``--duration``,
``--freq``, ``--t-step``, ``tune --kind``, ``export-c --constrained``,
``identify --out rig.toml``).

Errors a user can cause (bad parameters, files, scenarios) end the command with a
one-line message and exit status 2, never a traceback; a fault of a simulated
engagement exits with 3.
"""

from __future__ import annotations

import signal
import sys
from typing import Any

from ..errors import TwostageError
from .common import check_outputs, in_option_terms, load_rig, write_files
from .parser import build_parser
from .simulate import FAULT_EXIT

__all__ = ["FAULT_EXIT", "build_parser", "load_rig", "main", "write_files"]


def os_error_text(exc: OSError) -> str:
    """One line for an operating-system error: the path(s) it names and the system's words
    (``'out/run.csv': File too large``)."""
    words = exc.strerror or str(exc) or type(exc).__name__
    paths = [repr(str(p)) for p in (exc.filename, exc.filename2) if p is not None]
    where = " -> ".join(paths)
    from ..files import os_error_why

    words += os_error_why(exc)
    return f"{where}: {words}" if where else words


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``twostage`` console script."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = argv
    previous = _terminate_as_interrupt()
    try:
        check_outputs(args)
        return int(args.func(args))
    except TwostageError as exc:
        print(f"twostage: error: {in_option_terms(exc, args, argv)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, `ulimit -f`, a read-only or vanished folder: the
        # writers are atomic (files.py), so what was written before is whole or absent
        print(f"twostage: error: {os_error_text(exc)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("twostage: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled as an interrupt: the same clean stop (locks released, workers
    ended, no half-written file), the same ``twostage: interrupted`` and exit 130."""


def _terminate_as_interrupt() -> Any:
    """Make SIGTERM raise :class:`Terminated` in the main thread; the handler it replaced
    (None when not in the main thread, where no handler can be set)."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum: int, frame: Any) -> None:
        raise Terminated

    return signal.signal(signal.SIGTERM, handler)
