"""The layers of shimmylib, imports pointing down only, and no import circle.

Bottom to top: ``engines`` (generic numerics), ``runtime`` (cache, executors, fan-out), ``models``
(the physics), ``analyses`` (the paper's questions), ``compendium`` (the book's machinery). The table
:data:`MAY_IMPORT` says which packages each may import; every package of shimmylib must have a row.
Imports are read from the syntax trees (also those inside functions and ``TYPE_CHECKING`` blocks),
relative ones resolved, so nothing is imported to check. Each rule is also broken on purpose, in a
copy of the tree, to see that its check fails; so is the rule that no module takes another's private
names (``from x import _name``, ``x._name`` through an imported module).
"""

from __future__ import annotations

import ast
import functools
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "shimmylib"
#: package -> the shimmylib packages it may import besides itself (each layer those below it)
MAY_IMPORT: dict[str, frozenset[str]] = {
    "engines": frozenset(),
    "runtime": frozenset({"engines"}),
    "models": frozenset({"engines", "runtime"}),
    "analyses": frozenset({"engines", "runtime", "models"}),
    "compendium": frozenset({"engines", "runtime", "models", "analyses"}),
}
#: the top-level files (the package's face, the command line) may import every layer
TOP = ("__init__", "__main__")


def module_name(path: Path, root: Path) -> str:
    """Dotted name of the module at ``path`` in the tree whose package folder is ``root``."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules(root: Path) -> dict[str, Path]:
    """Every module of the tree, by dotted name."""
    return {module_name(p, root): p for p in sorted(root.rglob("*.py"))}


@functools.lru_cache(maxsize=None)
def _parsed(source: str) -> ast.Module:
    """The syntax tree of ``source`` (a copy of the tree parses each unchanged file once)."""
    return ast.parse(source)


def imported(path: Path, root: Path, known: dict[str, Path]) -> set[str]:
    """The modules of the tree that ``path`` imports, by dotted name.

    ``import a.b`` and ``from a.b import c`` name ``a.b``, or ``a.b.c`` where that is a module (a
    package's ``__init__`` that runs first is not counted: it is not what the importer uses).
    """
    name = module_name(path, root)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(_parsed(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            subs = {f"{module}.{a.name}" for a in node.names} & known.keys()
            out |= subs if subs and len(subs) == len(node.names) else subs | {module}
    return {m for m in out if m in known and m != name}


def graph(root: Path) -> dict[str, set[str]]:
    """Module -> the modules of the tree it imports."""
    known = modules(root)
    return {name: imported(path, root, known) for name, path in known.items()}


def layer(module: str) -> str:
    """The layer of ``shimmylib.<layer>...``, or the top-level module's name."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def layer_violations(root: Path) -> list[str]:
    """``"a imports b"`` for every import that :data:`MAY_IMPORT` forbids; a package without a row is one."""
    out = []
    packages = {p.name for p in root.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    out += [f"package {p!r} has no row in MAY_IMPORT" for p in sorted(packages - MAY_IMPORT.keys())]
    for module, targets in graph(root).items():
        own = layer(module)
        if own in TOP or own not in MAY_IMPORT:
            continue
        out += [f"{module} imports {t}" for t in sorted(targets)
                if layer(t) != own and (layer(t) in TOP or layer(t) not in MAY_IMPORT[own])]
    return out


def book_machinery_imports(root: Path) -> list[str]:
    """Imports of :mod:`shimmylib.compendium` from :mod:`shimmylib.analyses` (the rule of its own)."""
    return [f"{m} imports {t}" for m, targets in graph(root).items() if layer(m) == "analyses"
            for t in sorted(targets) if layer(t) == "compendium"]


def private_imports(root: Path) -> list[str]:
    """Private names taken across modules: ``from <module of the tree> import _name``, or
    ``alias._name`` where ``alias`` is a module of the tree that the file imports (dunders allowed)."""
    known = modules(root)
    out = []
    for name, path in known.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        tree = _parsed(path.read_text())
        aliases: dict[str, str] = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                base = package.split(".")[:len(package.split(".")) - node.level + 1] if node.level else []
                module = ".".join(base + ([node.module] if node.module else [])) if node.level else node.module or ""
                if module not in known:
                    continue
                for a in node.names:
                    if f"{module}.{a.name}" in known:
                        aliases[a.asname or a.name] = f"{module}.{a.name}"
                    elif a.name.startswith("_") and not a.name.startswith("__"):
                        out.append(f"{name} imports {module}.{a.name}")
            elif isinstance(node, ast.Import):
                aliases.update({a.asname: a.name for a in node.names if a.asname and a.name in known})
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")):
                out.append(f"{name} uses {aliases[node.value.id]}.{node.attr}")
    return sorted(set(out))


def circles(root: Path) -> list[list[str]]:
    """The import circles among the modules (strongly connected components of more than one module,
    or a module that imports itself), each sorted; Tarjan's algorithm."""
    g = graph(root)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(g[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1 or v in g[v]:
                found.append(sorted(component))

    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


# --------------------------------------------------------------------------- the rules, on the tree
def test_every_package_has_a_row_and_imports_point_down():
    assert not layer_violations(ROOT), "\n".join(layer_violations(ROOT))


def test_no_analysis_imports_the_book_machinery():
    assert not book_machinery_imports(ROOT), "\n".join(book_machinery_imports(ROOT))


def test_no_private_name_is_taken_across_modules():
    assert not private_imports(ROOT), "\n".join(private_imports(ROOT))


def test_no_import_circle():
    assert not circles(ROOT), circles(ROOT)


def test_the_table_is_a_strict_order_of_the_layers():
    """Each layer may import exactly the layers below it: the rows are nested, none imports itself."""
    rows = sorted(MAY_IMPORT.items(), key=lambda item: len(item[1]))
    for (low, below), (high, above) in zip(rows, rows[1:]):
        assert above == below | {low}, (low, high)


def test_the_graph_sees_relative_absolute_and_function_level_imports():
    g = graph(ROOT)
    assert "shimmylib.engines.codegen" in g["shimmylib.engines.basins.batched"]  # two levels up
    assert "shimmylib.runtime.executors" in g["shimmylib.runtime.fanout"]
    assert "shimmylib.engines.continuation.events" in g["shimmylib.engines.continuation.arclength"]  # in a function
    assert "shimmylib.engines.continuation.floquet" in g["shimmylib.engines.continuation.periodic"]  # from . import
    assert "shimmylib.engines.continuation" not in g["shimmylib.engines.continuation.periodic"]


# --------------------------------------------------------------------------- each rule broken on purpose
@pytest.fixture
def tree(tmp_path: Path) -> Path:
    """A copy of the package tree to break."""
    copy = tmp_path / "shimmylib"
    shutil.copytree(ROOT, copy, ignore=shutil.ignore_patterns("__pycache__"))
    return copy  # each test expects exactly the violation it plants: the copy starts clean


def _plant(tree: Path, where: str, text: str) -> None:
    path = tree / where
    path.write_text(path.read_text() + "\n\n" + text + "\n") if path.exists() else path.write_text(text + "\n")


FORBIDDEN = sorted((low, high) for low, allowed in MAY_IMPORT.items() for high in MAY_IMPORT
                   if high != low and high not in allowed)


@pytest.mark.parametrize("low, high", FORBIDDEN)
def test_a_planted_upward_import_is_seen(tree, low, high):
    """In every layer, an import of every layer it may not use: relative, inside a function."""
    target = next(m for m in sorted(modules(tree)) if layer(m) == high and m.count(".") == 2)
    _plant(tree, f"{low}/planted.py", f"def later():\n    from ..{target.split('.', 1)[1]} import something\n")
    assert layer_violations(tree) == [f"shimmylib.{low}.planted imports {target}"]


@pytest.mark.parametrize("low", sorted(MAY_IMPORT))
def test_a_planted_import_of_the_command_line_is_seen(tree, low):
    _plant(tree, f"{low}/planted.py", "import shimmylib.__main__")
    assert layer_violations(tree) == [f"shimmylib.{low}.planted imports shimmylib.__main__"]


def test_a_planted_import_of_the_book_machinery_from_an_analysis_is_seen(tree):
    _plant(tree, "analyses/stability.py", "from shimmylib.compendium.plotting import stability as plots")
    assert book_machinery_imports(tree) == ["shimmylib.analyses.stability imports shimmylib.compendium.plotting.stability"]


def test_a_planted_package_without_a_row_is_seen(tree):
    (tree / "extras").mkdir()
    _plant(tree, "extras/__init__.py", '"""A new layer nobody placed."""')
    assert layer_violations(tree) == ["package 'extras' has no row in MAY_IMPORT"]


def test_a_planted_circle_is_seen(tree):
    """The storage module importing the system contract (which imports the code generator, which
    imports storage), inside a function; then the Runge-Kutta tableau importing the DOP853 kernels."""
    _plant(tree, "engines/storage.py", "def later():\n    from .system import System\n")
    circle = ["shimmylib.engines.codegen", "shimmylib.engines.storage", "shimmylib.engines.system"]
    assert circles(tree) == [circle]
    _plant(tree, "engines/rk.py", "from .dynamics import kernels")
    assert sorted(circles(tree)) == [circle, ["shimmylib.engines.dynamics.kernels", "shimmylib.engines.rk"]]


def test_a_planted_private_import_is_seen(tree):
    """A private helper imported from another module, and one read through a module alias."""
    _plant(tree, "models/tyre.py", "from .parameters import _hidden")
    _plant(tree, "analyses/design.py", "from ..engines import system as sysmod\n\nKEY = sysmod._hidden_key")
    assert private_imports(tree) == ["shimmylib.analyses.design uses shimmylib.engines.system._hidden_key",
                                     "shimmylib.models.tyre imports shimmylib.models.parameters._hidden"]
