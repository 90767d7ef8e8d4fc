"""Every benchmark against its strongest baseline, in one process; writes docs/speed.md.

    python benchmarks/run.py [--quick] [--out docs/speed.md] [--against docs/speed.json]
    python benchmarks/run.py --from-json docs/speed.json   (re-render, measure nothing)

Each section times a case and its baseline on the same inputs in the same repetition, so
a ratio compares like with like whatever the machine does meanwhile. A section runs
``--repeat`` times (7; 3 with ``--quick``, which also shortens the inputs and skips the
10,000-scenario sweep and ``reproduce``), the sections' repetitions interleaved over the
run; the file reports each case's median and p99 over all its samples, and the
*speed-up* (baseline time / case time) of every repetition: their median and their range,
the spread. ``--against`` reads another run's JSON and says, ratio by ratio, whether the two
runs agree within the spread the earlier run reports.

Sections (in ``speed/``: ``harness.py`` times them, each ``sec_*.py`` is one, ``sections.py``
runs them in turn, ``docs_blocks.py`` renders them):

1. the paper's MPC step against the strongest numpy baseline (the same folded law as one
   precomputed coefficient row, the same ``step(x, r)``), a naive numpy step and OSQP;
2. the constrained MPC (the unconstrained optimum, a feasibility check, DAQP when a bound
   is active) against DAQP and OSQP solving exactly its QP (the same lambda, voltage and
   slew bounds) on every step, the moves' agreement beside the times;
3. the exported C step against a plain C loop doing the same arithmetic (the folded law's
   ~20 multiply-adds, no checks), one executable, the same inputs; the plant FMU's C step
   against the Python plant;
4. one simulated second of the default hysteretic rig (design included), wall and CPU time,
   against the 0.11.0 path (scipy's ``expm`` at the design, which leaves OpenBLAS threads
   spinning, and the array evaluation of the amplifier and Bouc-Wen in every sample);
5. a robustness study's and a sweep's batch engine against the single-run loop;
6. once each, not with ``--quick``: the 10,000-scenario sweep of ``sweep_10k.toml`` on 2
   processes, and ``twostage reproduce`` on the defaults against ``--workers 1``.

The headline figures of the README and the speed tables of ``docs/controllers.md``,
``docs/export.md``, ``docs/robustness.md`` and ``docs/sweeps.md`` are blocks this script
rewrites from the same results
(``<!-- speed:NAME -->`` ... ``<!-- /speed -->``); ``tests/test_readme.py`` checks that they
match ``docs/speed.json``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent / "speed"))  # the harness, sections

import docs_blocks  # noqa: E402
import sections  # noqa: E402
from harness import write_atomic  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="3 repetitions, shorter inputs, no one-off commands (under a minute)")
    parser.add_argument("--repeat", type=int, default=None, help="repetitions per section")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "speed.md",
                        help="the Markdown file (its JSON beside it, .json)")
    parser.add_argument("--against", type=Path, default=None,
                        help="another run's JSON: check every ratio against it")
    parser.add_argument("--no-docs", action="store_true",
                        help="do not rewrite the README's and the docs' speed blocks")
    parser.add_argument("--from-json", type=Path, default=None, metavar="FILE.json",
                        help="measure nothing: render --out and the blocks from a saved run")
    args = parser.parse_args(argv)
    repeat = args.repeat or (3 if args.quick else 7)
    if repeat < 2:
        parser.error(f"--repeat = {repeat}: accepted >= 2 (a spread needs two repetitions)")
    previous = json.loads(args.against.read_text()) if args.against else None
    if args.from_json is not None:
        results = json.loads(args.from_json.read_text())
    else:
        results = sections.run_all(repeat=repeat, quick=args.quick,
                                 say=lambda s: print(s, flush=True))
    markdown = docs_blocks.render(results)
    write_atomic(args.out, markdown)
    write_atomic(args.out.with_suffix(".json"), json.dumps(results, indent=1) + "\n")
    print(markdown)
    print(f"wrote {args.out} and {args.out.with_suffix('.json')}")
    if not args.no_docs:
        for path in docs_blocks.update_blocks(ROOT, results):
            print(f"rewrote the speed blocks of {path.relative_to(ROOT)}")
    if previous is not None:
        lines, ok = docs_blocks.agreement(previous, results)
        print("\n".join(lines))
        return 0 if ok else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
