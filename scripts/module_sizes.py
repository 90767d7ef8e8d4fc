"""The package's module sizes at two commits, side by side (issue 30's module-size table):

    python scripts/module_sizes.py [BEFORE] [AFTER]     (default: 499b15e and HEAD)

Lines of every ``src/twostage/**/*.py`` at each commit (``git show``, nothing checked out),
the largest of either, the total, the count of modules over 400 lines, and where the big
ones of BEFORE went.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sizes(rev: str) -> dict[str, int]:
    """Lines of each module of ``src/twostage`` at ``rev``."""
    names = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, "src/twostage"],
                           capture_output=True, text=True, check=True, cwd=ROOT).stdout.split()
    out = {}
    for name in names:
        if name.endswith(".py"):
            text = subprocess.run(["git", "show", f"{rev}:{name}"], capture_output=True,
                                  text=True, check=True, cwd=ROOT).stdout
            out[name.removeprefix("src/twostage/")] = text.count("\n")
    return out


def main() -> None:
    before_rev = sys.argv[1] if len(sys.argv) > 1 else "499b15e"
    after_rev = sys.argv[2] if len(sys.argv) > 2 else "HEAD"
    before, after = sizes(before_rev), sizes(after_rev)
    top = sorted(set(before) | set(after), key=lambda m: -max(before.get(m, 0),
                                                               after.get(m, 0)))[:25]
    print(f"| module | {before_rev} | {after_rev} |\n| --- | --- | --- |")
    for m in top:
        print(f"| {m} | {before.get(m, '-')} | {after.get(m, '-')} |")
    for label, s in ((before_rev, before), (after_rev, after)):
        print(f"{label}: {len(s)} modules, {sum(s.values())} lines, "
              f"{sum(v > 400 for v in s.values())} over 400 lines, largest "
              f"{max(s, key=lambda k: s[k])} ({max(s.values())})")


if __name__ == "__main__":
    main()
