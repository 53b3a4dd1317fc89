"""The layering: scalejam_core never imports the viewer; no import cycles; no private names
across modules; only scalejam_core._engine imports the compiled kernel.

The import checks read the source (the AST of every module of ``scalejam_core`` and ``app``),
so an import inside a function (a deferred import, which hides a cycle from Python) counts as
much as one at the top of the file. ``if TYPE_CHECKING:`` imports count too: a type-only cycle
is still a cycle for a reader.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from collections.abc import Iterable, Iterator
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("scalejam_core", "app")


@cache
def _modules() -> dict[str, tuple[Path, bool]]:
    """Dotted module name -> (file, is a package's __init__)."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            out[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return out


def _imports(name: str) -> Iterator[tuple[str, str | None, int]]:
    """(module imported from, name imported or None for ``import x``, line) of one module."""
    path, is_pkg = _modules()[name]
    package = name if is_pkg else name.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for alias in node.names:
                yield mod, alias.name, node.lineno
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node.lineno


def _targets(mod: str, what: str | None) -> list[str]:
    """The project module an import statement reads: ``from pkg import sub`` reads the module
    sub, ``from pkg import name`` the package."""
    mods = _modules()
    if what is not None and f"{mod}.{what}" in mods:
        return [f"{mod}.{what}"]
    return [mod] if mod in mods else []


def _ancestor(pkg: str, name: str) -> bool:
    return name.startswith(pkg + ".")


def _graph() -> dict[str, set[str]]:
    """Module -> the modules it imports. An import from one's own ancestor package (``from ..
    import __version__``) is left out: Python runs a package's ``__init__`` before any of its
    modules, so such a name is read from an ``__init__`` already running, not a dependency
    whose order anyone must untangle."""
    return {name: {t for mod, what, _ in _imports(name) for t in _targets(mod, what)
                   if t != name and not _ancestor(t, name)}
            for name in _modules()}


def _cycles(graph: dict[str, set[str]]) -> list[frozenset[str]]:
    """The strongly connected components with more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = set()
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.add(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(frozenset(comp))
    return out


def _private_modules(path: str) -> list[int]:
    return [i for i, part in enumerate(path.split(".")) if part.startswith("_")
            and not part.startswith("__")]


def _private_imports(name: str,
                     imports: Iterable[tuple[str, str | None, int]] | None = None) -> list[str]:
    """Private names this module imports from other project modules, as 'module: what'.

    A private name (``_x``) defined in a module is that module's own. A private *module*
    (``pkg/_m.py``) is its package's: modules inside ``pkg`` (and its subpackages) may import
    it, which is what the leading underscore of a file name means; no one outside may.
    """
    bad = []
    for mod, what, line in _imports(name) if imports is None else imports:
        if mod.split(".")[0] not in PACKAGES:
            continue
        full = mod if what is None else f"{mod}.{what}"
        as_module = full in _modules()
        for i in _private_modules(full if as_module or what is None else mod):
            owner = ".".join(full.split(".")[:i])
            if not (name == owner or name.startswith(owner + ".")):
                bad.append(f"{name}:{line}: {'.'.join(full.split('.')[:i + 1])}")
        if what and what.startswith("_") and not what.startswith("__") and not as_module:
            bad.append(f"{name}:{line}: {mod}.{what}")
    return sorted(set(bad))


def test_core_does_not_import_viser():
    code = ("import sys, scalejam_core, scalejam_core.cli, scalejam_core.validate; "
            "from scalejam_core import compare, get_preset; p = get_preset('tension'); "
            "compare(p.design, p.protocol); "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'app', 'scalejam_app')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_import_scanner_sees_deferred_imports_and_cycles():
    """The checks below can fail: a deferred import is seen, and a cycle through it is found."""
    deferred = [(m, w) for m, w, _ in _imports("scalejam_core.studies.maps")
                if m == "scipy.stats"]
    assert deferred == [("scipy.stats", "qmc")]  # imported inside robustness()
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [
        frozenset({"a", "b", "c"})]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    # a private name and a private module used from outside its package are both seen
    assert _private_imports("app.x", [("scalejam_core.cli._common", "format_value", 3),
                                      ("scalejam_core.results", "_ROWS", 4),
                                      ("scalejam_core", "_engine", 5)]) == [
        "app.x:3: scalejam_core.cli._common", "app.x:4: scalejam_core.results._ROWS",
        "app.x:5: scalejam_core._engine"]
    assert _private_imports("scalejam_core.batch", [("scalejam_core", "_engine", 1)]) == []


def test_no_import_cycles():
    cycles = _cycles(_graph())
    core = [c for c in cycles if any(m.startswith("scalejam_core") for m in c)]
    assert core == [], f"import cycles in scalejam_core: {[sorted(c) for c in core]}"
    app = [sorted(c) for c in cycles if c not in core]
    assert app == [], f"import cycles in app: {app}"


def test_no_private_names_across_modules():
    bad = []
    for name in _modules():
        bad.extend(_private_imports(name))
    assert bad == [], "private names imported across modules:\n" + "\n".join(bad)


def test_only_the_engine_imports_the_kernel():
    for kernel in ("scalejam_core._kernel", "scalejam_core._arm_kernel"):
        users = sorted({name for name in _modules() for mod, what, _ in _imports(name)
                        if kernel in _targets(mod, what)})
        assert users == ["scalejam_core._engine"], (kernel, users)
