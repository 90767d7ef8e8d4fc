"""The package's layers: no import circle, no import going up, no private name across packages.

Read from the source with :mod:`ast` (nothing is imported): every ``import`` and
``from ... import`` of a ``twostage`` module, at module level *and inside functions* (an
in-function import hides a circle from Python, not from this test); only imports under
``if TYPE_CHECKING:`` are left out (they never run). Importing ``a.b.c`` also imports the
packages ``a.b`` and ``a``, so those count as edges too.

The layers, lowest first (a module may import its own layer and those below):

=====  ==========================================================================
layer  modules
=====  ==========================================================================
0      ``_version``, ``errors``, ``units``, ``limits``, ``textfiles``, ``progress`` (counted
       progress lines)
1      ``params`` and ``config`` (the rig's parameters), ``presets``, ``files`` (the atomic
       writers)
2      ``linear``, ``hysteresis``, ``plant``
3      ``control``
4      ``sim``, ``runner``, ``plotting``, ``htmlpage`` (rendering primitives)
5      ``vehicle``
6      ``rows`` (the one row runner)
7      ``sweep``, ``robust``, ``experiments``, ``ident``, ``sizing``, ``export``,
       ``analysis``, ``io`` (logs and references read)
8      ``report``
9      ``pipelines``
10     ``cli``, the package itself (``twostage/__init__``)
=====  ==========================================================================
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "twostage"
LAYERS = [("_version", "errors", "units", "limits", "textfiles", "progress"),
          ("params", "config", "presets", "files"), ("linear", "hysteresis", "plant"), ("control",),
          ("sim", "runner", "plotting", "htmlpage"), ("vehicle",), ("rows",),
          ("sweep", "robust", "experiments", "ident", "sizing", "export", "analysis", "io"),
          ("report",), ("pipelines",), ("cli", "")]
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in SRC.rglob("*.py"):
        parts = ["twostage", *path.relative_to(SRC).with_suffix("").parts]
        package = parts[-1] == "__init__"
        out[".".join(parts[:-1] if package else parts)] = (path, package)
    return out


MODULES = _modules()


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the import nodes under ``if TYPE_CHECKING:``."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for child in node.body:
                skip.update(id(n) for n in ast.walk(child))
    return skip


def _imports() -> list[tuple[str, str, str | None, int]]:
    """(importer, imported module, the name taken from it or None, line) of every import."""
    found = []
    for mod, (path, package) in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_checking_nodes(tree)
        base = mod.split(".") if package else mod.split(".")[:-1]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                found += [(mod, a.name, None, node.lineno) for a in node.names
                          if a.name.startswith("twostage")]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    up = base[:len(base) - (node.level - 1)]
                    target = ".".join(up + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if not target.startswith("twostage"):
                    continue
                for a in node.names:
                    sub = f"{target}.{a.name}"
                    found.append((mod, sub, None, node.lineno) if sub in MODULES
                                 else (mod, target, a.name, node.lineno))
    return found


IMPORTS = _imports()


def _edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for mod, target, _, _ in IMPORTS:
        while target in MODULES and target != mod and not mod.startswith(target + "."):
            edges[mod].add(target)
            if "." not in target:
                break
            target = target.rsplit(".", 1)[0]
    return edges


def _layer(mod: str) -> int:
    parts = mod.split(".")
    return LAYER[parts[1] if len(parts) > 1 else ""]


def test_every_module_has_a_layer() -> None:
    missing = sorted({m.split(".")[1] for m in MODULES if "." in m} - set(LAYER))
    assert not missing, f"add them to LAYERS: {missing}"


def test_no_import_circle() -> None:
    """Tarjan's strongly connected components of the module graph: none larger than one."""
    edges = _edges()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    circles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                circles.append(sorted(comp))

    for v in MODULES:
        if v not in index:
            visit(v)
    assert not circles, circles


def test_no_import_goes_up() -> None:
    up = sorted(f"{mod}:{line} imports {target}" for mod, target, _, line in IMPORTS
                if target in MODULES and _layer(target) > _layer(mod))
    assert not up, "\n".join(up)


def test_no_private_name_across_packages() -> None:
    def package(mod: str) -> str:
        path, is_package = MODULES[mod]
        return mod if is_package else mod.rsplit(".", 1)[0]

    crossing = sorted(f"{mod}:{line} takes {name} from {target}"
                      for mod, target, name, line in IMPORTS
                      if name is not None and name.startswith("_") and not name.startswith("__")
                      and target in MODULES and package(target) != package(mod))
    crossing += sorted(f"{mod}:{line} imports the private module {target}"
                       for mod, target, _, line in IMPORTS
                       if any(p.startswith("_") and not p.startswith("__")
                              for p in target.split(".")[1:])
                       and target.rsplit(".", 1)[0] != package(mod)
                       and target != "twostage._version")
    assert not crossing, "\n".join(crossing)


@pytest.mark.parametrize("source", [
    "from .b import f\n", "def g():\n    from .b import f\n"])
def test_the_checker_sees_a_circle(source: str, tmp_path: Path) -> None:
    """The checker itself on a two-module package (a circle through a lazy import too)."""
    global MODULES, IMPORTS
    pkg = tmp_path / "twostage"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(source)
    (pkg / "b.py").write_text("from .a import g\n")
    saved = (MODULES, IMPORTS, globals()["SRC"])
    try:
        globals()["SRC"] = pkg
        MODULES = _modules()
        IMPORTS = _imports()
        with pytest.raises(AssertionError, match="twostage.a"):
            test_no_import_circle()
    finally:
        MODULES, IMPORTS, globals()["SRC"] = saved
