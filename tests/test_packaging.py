"""The package as a user and a downstream project get it (issue 20): what each part imports is
declared for it, the command line starts without the model's heavy imports, the sdist carries
what its tests need, the wheel its type markers, and the explorer says how to install it."""

from __future__ import annotations

import ast
import importlib.metadata
import re
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
tomllib = pytest.importorskip("tomllib")  # 3.11+
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
OWN = {"scalejam_core", "app", "scalejam_app"}


def _names(reqs: list[str]) -> set[str]:
    """Distribution names of requirements; dask[distributed] brings the distributed package."""
    out = set()
    for r in reqs:
        name = re.match(r"[A-Za-z0-9_.-]+", r)[0].lower().replace("_", "-")
        out.add(name)
        if name == "dask" and "[distributed]" in r:
            out.add("distributed")
    return out


def _imports(package: str) -> tuple[set[str], set[str]]:
    """(top-level names imported at module level, those imported inside functions) of the
    third-party packages ``package`` imports, outside ``if TYPE_CHECKING:`` blocks."""
    top: set[str] = set()
    inner: set[str] = set()
    for path in (ROOT / package).rglob("*.py"):
        tree = ast.parse(path.read_text())
        guarded = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                   and ast.unparse(node.test) == "TYPE_CHECKING" for n in ast.walk(node)}
        nested = {id(n) for node in ast.walk(tree)
                  if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)
                  for n in ast.walk(node)}
        for node in ast.walk(tree):
            if id(node) in guarded:
                continue
            if isinstance(node, ast.Import):
                mods = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                mods = [node.module]
            else:
                continue
            for m in mods:
                name = m.split(".")[0]
                if name not in sys.stdlib_module_names and name not in OWN:
                    (inner if id(node) in nested else top).add(name)
    return top, inner


def _distributions(modules: set[str]) -> set[str]:
    dists = importlib.metadata.packages_distributions()
    return {d.lower().replace("_", "-") for m in modules for d in dists.get(m, [m])}


def test_each_part_declares_what_it_imports():
    """The core's module-level imports are its dependencies; what it imports when a command
    runs is a dependency or an extra (cluster, study, zarr); the explorer's are the core's plus
    the explorer extra (issue 20.7: zstandard, websockets and msgspec were undeclared)."""
    base = _names(PYPROJECT["project"]["dependencies"])
    extras = PYPROJECT["project"]["optional-dependencies"]
    explorer = _names(extras["explorer"])
    optional = _names(extras["cluster"] + extras["study"] + extras["zarr"])
    core_top, core_inner = _imports("scalejam_core")
    assert _distributions(core_top) <= base, _distributions(core_top) - base
    assert _distributions(core_inner) <= base | optional, \
        _distributions(core_inner) - base - optional
    assert "viser" not in _distributions(core_top | core_inner)
    app_top, app_inner = _imports("app")
    assert _distributions(app_top | app_inner) <= base | explorer, \
        _distributions(app_top | app_inner) - base - explorer
    from scalejam_app import EXPLORER_PACKAGES

    assert _names(list(EXPLORER_PACKAGES)) == explorer
    assert {"zstandard", "websockets", "msgspec", "viser"} <= _distributions(app_top)


def test_every_test_dependency_and_the_build_backend_are_bounded():
    for req in [*PYPROJECT["project"]["optional-dependencies"]["test"],
                *PYPROJECT["build-system"]["requires"]]:
        if req.startswith("scalejam["):
            continue
        assert "<" in req or "==" in req, f"{req}: no upper bound"
    assert PYPROJECT["project"]["license"] == "MIT"  # SPDX, not the table setuptools retires
    assert PYPROJECT["project"]["license-files"] == ["LICENSE"]


def test_help_does_not_import_the_model_meshes_or_the_viewer():
    """`scalejam --help` and `scalejam presets` load neither numba, trimesh nor viser (their
    time is benchmarks/bench_startup.py's)."""
    for argv in (["--help"], ["presets"], ["serve", "--help"], ["simulate", "--help"]):
        code = ("import sys\nfrom scalejam_app.cli import main\ntry:\n    main(sys.argv[1:])\n"
                "except SystemExit:\n    pass\n"
                "print(sorted({m.split('.')[0] for m in sys.modules} & "
                "{'numba', 'trimesh', 'viser', 'scipy', 'xarray', 'plotly'}))")
        r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                           check=False)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip().splitlines()[-1] == "[]", (argv, r.stdout[-300:])


def test_serve_without_the_explorer_says_how_to_install_it():
    code = ("import sys\nsys.modules['viser'] = None\nfrom scalejam_app.cli import main\n"
            "sys.exit(main(sys.argv[1:]))")
    for argv in (["serve", "--port", "0"], ["report", "tension", "--out", "r.html"]):
        r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True,
                           text=True, check=False, timeout=120)
        assert r.returncode == 2, r.stderr
        assert "viser is not installed" in r.stderr
        assert "pip install 'scalejam[explorer]'" in r.stderr and "Traceback" not in r.stderr


def test_version_flag_and_citation_agree_with_the_package():
    import scalejam_core

    r = subprocess.run([sys.executable, "-m", "scalejam_core", "--version"],
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0 and r.stdout.strip() == f"scalejam {scalejam_core.__version__}"
    cff = (ROOT / "CITATION.cff").read_text()
    assert f'version: "{scalejam_core.__version__}"' in cff
    assert "Stiffness Control of Soft Robotic Manipulator" in cff  # the paper, beside the code


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """The sdist and the wheel, built by the project's backend (no network, no isolation) from
    a copy of the tree, so that the build leaves nothing in the checkout."""
    import shutil

    src = tmp_path_factory.mktemp("src") / "scalejam"
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", ".hypothesis"))
    out = tmp_path_factory.mktemp("dist")
    files = []
    for hook in ("build_sdist", "build_wheel"):
        code = f"import sys\nfrom setuptools import build_meta\nbuild_meta.{hook}(sys.argv[1])"
        r = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code,
                            str(out)], cwd=src, capture_output=True, text=True, check=False)
        assert r.returncode == 0, r.stderr[-2000:]
        assert "Deprecat" not in r.stderr  # no license-table deadline (issue 20.3)
        files.append(next(out.glob("*.tar.gz" if hook == "build_sdist" else "*.whl")))
    return tuple(files)


def test_the_wheel_carries_every_package_the_type_markers_and_the_page_script(built):
    names = set(zipfile.ZipFile(built[1]).namelist())
    app = PYPROJECT["project"]["scripts"]["scalejam"].split(".")[0]  # its installed name
    assert {"scalejam_core/py.typed", f"{app}/py.typed", f"{app}/web/explorer.js"} <= names
    for folder, installed in (("scalejam_core", "scalejam_core"), ("app", app)):
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.relative_to(ROOT / folder).as_posix()
            assert f"{installed}/{rel}" in names, rel  # no subpackage left out
    assert not any(n.startswith(("tests/", "examples/")) for n in names)


@pytest.mark.slow
def test_the_sdists_tests_collect_from_the_unpacked_folder(built, tmp_path):
    """Issue 20.5: the sdist shipped test_*.py without conftest.py and the helper modules."""
    with tarfile.open(built[0]) as tar:
        tar.extractall(tmp_path, filter="data")
    (src,) = tmp_path.iterdir()
    shipped = {p.name for p in (src / "tests").iterdir()}
    helpers = {p.name for p in (ROOT / "tests").glob("*.py")}
    assert helpers <= shipped, helpers - shipped
    r = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                        "-p", "no:cacheprovider", "tests"], cwd=src, capture_output=True,
                       text=True, check=False)
    assert r.returncode == 0, r.stdout[-3000:]
    assert re.search(r"^\d+ tests collected", r.stdout, re.M), r.stdout[-500:]
    assert "error" not in r.stdout.splitlines()[-1]


def test_startup_benchmark_runs(tmp_path):
    """Its smoke run (the figures are quoted from full runs in the README, not asserted)."""
    out = tmp_path / "startup.json"
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_startup.py"),
                        "--quick", "--json", str(out)], capture_output=True, text=True,
                       check=False)
    assert r.returncode == 0, r.stderr
    assert "x baseline" in r.stdout and "scalejam presets" in r.stdout
    import json

    doc = json.loads(out.read_text())
    assert {"baseline", "scalejam --help", "scalejam presets"} <= set(doc)


@pytest.mark.slow
def test_a_cold_kernel_cache_is_compiled_with_a_message_once(tmp_path):
    """Issue 20.9: the first run after an install compiled for a minute in silence."""
    import os

    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    cmd = [sys.executable, "-m", "scalejam_core", "simulate", "tension", "--steps", "64",
           "--json"]
    first = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    assert first.returncode == 0, first.stderr
    assert "compiling the model's kernel" in first.stderr
    assert re.search(r"kernel compiled and cached in \d+ s", first.stderr)
    again = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    assert again.returncode == 0 and again.stderr == ""
    assert again.stdout == first.stdout  # the same numbers, from the cached kernel


def test_a_users_own_app_module_does_not_shadow_the_explorer(tmp_path):
    """Issue 20.1: the wheel installed a top-level `app`; in a folder holding the user's own
    app.py, `from app.plots import ...` failed and `python -m app` ran the user's file."""
    (tmp_path / "app.py").write_text("raise SystemExit('the user app ran')\n")
    code = ("import importlib.util, scalejam_app.plots as p\n"
            "print(importlib.util.find_spec('app').origin, callable(p.hysteresis_traces))")
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                       text=True, check=False)
    assert r.returncode == 0, r.stderr
    origin, ok = r.stdout.split()
    assert Path(origin).resolve() == (tmp_path / "app.py").resolve() and ok == "True"
    r = subprocess.run([sys.executable, "-m", "scalejam_app", "--help"], cwd=tmp_path,
                       capture_output=True, text=True, check=False)
    assert r.returncode == 0 and "--port" in r.stdout, r.stderr
