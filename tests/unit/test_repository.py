"""The repository stands alone: no tracked file points outside the checkout.

A clone has neither the design notes nor the paper's source that the project was
started from, so the code and docs cite the paper by its bibliographic reference and
point to docs/ instead.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from helpers.source_modules import module_files

ROOT = Path(__file__).resolve().parents[2]

# Built from parts so that this file does not match itself.
FORBIDDEN = ("../" + "shared", "shared/" + "DESIGN", "shared/" + "seed", "DESIGN" + " §", "DESIGN" + ".md",
             "seed/" + "paper.tex")


def tracked_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, check=True, capture_output=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    return [ROOT / name for name in out.decode().split("\0") if name]


def test_no_tracked_file_refers_outside_the_repository():
    offenders = []
    for path in tracked_files():
        if not path.is_file():
            continue          # deleted in the work tree, not yet committed
        data = path.read_bytes()
        if b"\0" in data[:4096]:
            continue          # binary (figures)
        text = data.decode("utf-8", errors="replace")
        for lineno, line in enumerate(text.splitlines(), 1):
            for bad in FORBIDDEN:
                if bad in line:
                    offenders.append(f"{path.relative_to(ROOT)}:{lineno}: {bad}")
    assert not offenders, "files refer to material outside the repository:\n" + "\n".join(offenders)


def test_readme_cites_the_paper_and_links_the_docs():
    readme = (ROOT / "README.md").read_text()
    assert "arXiv:2407.15004" in readme
    for doc in ("docs/architecture.md", "docs/method.md", "docs/equations.md"):
        assert doc in readme
        assert (ROOT / doc).is_file(), doc


def _module_imports() -> dict[str, set[str]]:
    """Every module under src/<package>/<package>/ and the project modules it imports
    (at any depth: a function-level import is still a dependency)."""
    import ast

    mods = module_files(inits=True)
    edges = {m: set() for m in mods}
    for mod, path in mods.items():
        pkg = mod if path.stem == "__init__" else mod.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom):
                base = pkg if node.level else ""
                target = ".".join(p for p in (base, node.module or "") if p)
                names = [target] + [f"{target}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            edges[mod] |= {n for n in names if n in mods and n != mod}
    return edges


def test_no_import_cycle_between_modules():
    edges = _module_imports()
    assert "sumo_bridge.run_files" in edges and "sumo_bridge.scenario" in edges["sumo_bridge.run_files"]
    cycles, state = [], {}

    def visit(mod, stack):
        state[mod] = "open"
        stack.append(mod)
        for dep in sorted(edges[mod]):
            if state.get(dep) == "open":
                cycles.append(" -> ".join(stack[stack.index(dep):] + [dep]))
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[mod] = "done"

    for mod in sorted(edges):
        if mod not in state:
            visit(mod, [])
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


def test_equations_table_names_existing_code_and_tests():
    """docs/equations.md stays true: every function and test it names exists."""
    import importlib
    import re

    rows = [line.split("|")[1:-1] for line in (ROOT / "docs/equations.md").read_text().splitlines()
            if line.startswith("| ") and not line.startswith("| label") and not line.startswith("| ---")]
    assert len(rows) >= 30
    missing, checked = [], 0
    for cells in rows:
        assert len(cells) == 5, cells
        for name in re.findall(r"`((?:ecolc_\w+|sumo_bridge)(?:\.\w+)+)`", cells[3]):
            parts = name.split(".")
            obj = importlib.import_module(".".join(parts[:2]))
            for attr in parts[2:]:
                obj = getattr(obj, attr, None)
            checked += 1
            if obj is None:
                missing.append(name)
        for path, test in re.findall(r"`(tests/[\w/]+\.py)::(\w+)`", cells[4]):
            checked += 1
            if f"def {test}(" not in (ROOT / path).read_text():
                missing.append(f"{path}::{test}")
    assert checked > 40
    assert not missing, "docs/equations.md names what does not exist:\n" + "\n".join(missing)


#: The vehicle's rclpy-free cores: every module but the node and its message conversion
#: (tests/unit/test_node_conversions.py) has a test module named after it.
CORE_PACKAGES = ("ecolc_model", "ecolc_estimator", "ecolc_predictor", "ecolc_controller")


def test_every_core_module_has_a_test_module_named_after_it():
    tests = {p.stem for p in (ROOT / "tests").glob("*/test_*.py")}
    missing = []
    for pkg in CORE_PACKAGES:
        for path in sorted((ROOT / "src" / pkg / pkg).glob("*.py")):
            if path.stem in ("__init__", "node", "convert"):
                continue
            stem = f"test_{path.stem}"
            if stem not in tests and not any(t.startswith(stem + "_") for t in tests):
                missing.append(f"{pkg}.{path.stem}")
    assert not missing, "core modules without tests/*/test_<module>[_*].py: " + ", ".join(missing)


def test_every_name_the_benchmarks_import_from_the_project_exists():
    """bench/ is not run by the suite; a rename in src/ must not leave it broken."""
    import ast
    import importlib

    project = ("ecolc_", "sumo_bridge")
    missing = []
    for path in sorted((ROOT / "bench").glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if not (isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(project)):
                continue
            module = importlib.import_module(node.module)
            for alias in node.names:
                if hasattr(module, alias.name):
                    continue
                try:
                    importlib.import_module(f"{node.module}.{alias.name}")
                except ImportError:
                    missing.append(f"{path.name}: from {node.module} import {alias.name}")
    assert not missing, "\n".join(missing)
