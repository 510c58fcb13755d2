"""Every module, object and file that docs/*.md and the README name exists.

Five forms are checked: a full dotted name (`ecolc_eval.studies.oracle_replay`,
`ecolc_model.ego.EgoState`), a module-qualified one in backticks (`sim.SumoSession`,
`run_graph.run_scenario`: some module of that name holds it), a file name in backticks
(`predictor_cycle.py`) or a repository path (`src/ecolc_model/ecolc_model/vehicle.py`,
`tests/unit/test_x.py`, globs allowed), and the package table of docs/architecture.md, whose
node classes and core modules are named relative to the row's package, and a bare class name in
backticks (`TrueLaneChange`, `CellGrid`: a class, function or constant some module of ours
defines, a message of msg/, a Python builtin, or one of the few outside names of
:data:`OUTSIDE_NAMES`) or a private one (`_advance`: a function or method of ours). A dotted parameter
name (`mpc.timeout_s`, the keys of config/*.yaml) is not a module path. The docstrings' full
cross references (:class:`~ecolc_model.ego.EgoState`) are held to the same rule.
"""
from __future__ import annotations

import functools
import importlib
import inspect
import re
from pathlib import Path

import pytest
import yaml

from helpers.source_modules import module_files

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file())

FULL_NAME = re.compile(r"\b((?:%s)(?:\.[A-Za-z_]\w*)+)" % "|".join(PACKAGES))
QUALIFIED = re.compile(r"`([a-z_]\w*)\.([A-Za-z_]\w*)(?:\(\))?`")
FILE_NAME = re.compile(r"`([\w-]+\.py)`")
REPO_PATH = re.compile(r"(?<![\w/.<-])((?:src|tests|bench|tools|config|launch|scenarios|experiments|docs|msg|docker)"
                       r"/[\w./*-]*[\w*])")
QUOTED_ERROR = re.compile(r"`error: [^`]*`")
#: A CamelCase name in backticks (`SumoSession`, `LaneChangeParams()`), not dotted.
BARE_CLASS = re.compile(r"`([A-Z][a-z0-9]+(?:[A-Z][A-Za-z0-9]*)+)(?:\(\))?`")
#: A private name in backticks (`_advance`): some function or method of ours.
BARE_PRIVATE = re.compile(r"`(_[a-z]\w*)(?:\(\))?`")
#: Outside classes the docs name bare, with the module that defines them.
OUTSIDE_NAMES = {"EventsExecutor": "rclpy.experimental", "InvalidHandle": "rclpy._rclpy_pybind11",
                 "UnscentedKalmanFilter": "filterpy.kalman"}
FILE_SUFFIXES = {"py", "yaml", "json", "md", "xml", "mcap", "csv", "png", "txt", "sh", "toml"}


def doc_files() -> list[Path]:
    return sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def module_stems() -> dict[str, list[str]]:
    """Module stem -> the dotted modules of that name (``sim`` -> ``['sumo_bridge.sim']``)."""
    stems: dict[str, list[str]] = {}
    for module in module_files():
        stems.setdefault(module.rsplit(".", 1)[1], []).append(module)
    return stems


def module_stems_of(pkg: str) -> list[str]:
    return sorted(p.stem for p in (ROOT / "src" / pkg / pkg).glob("*.py") if p.stem != "__init__")


def parameter_names() -> set[str]:
    """The nodes' parameter names (``mpc.timeout_s``, ``gate.hold_limit_s``, ...)."""
    names = set()
    for path in (ROOT / "config").glob("*.yaml"):
        for node in (yaml.safe_load(path.read_text()) or {}).values():
            names |= set((node or {}).get("ros__parameters", {}))
    return names


def resolves(dotted: str) -> bool:
    """Whether ``pkg.module[.attr...]`` names an importable module or an attribute of one. A
    class or function must be named where it is defined: the module it was imported into is
    not its path (``plan_check.EgoState`` is ``ego.EgoState``)."""
    parts = dotted.split(".")
    obj, i = importlib.import_module(parts[0]), 1
    while i < len(parts):
        nxt = getattr(obj, parts[i], None)
        if nxt is None:
            try:
                nxt = importlib.import_module(".".join(parts[:i + 1]))
            except ModuleNotFoundError:
                return False
        elif inspect.ismodule(obj) and (inspect.isclass(nxt) or inspect.isfunction(nxt)):
            if nxt.__module__ != obj.__name__:
                return False
        obj, i = nxt, i + 1
    return True


def tracked_py_names() -> set[str]:
    return {p.name for d in ("src", "tests", "bench", "tools") for p in (ROOT / d).rglob("*.py")}


def path_exists(path: str) -> bool:
    """A path that exists (a glob: one that matches); a one-letter file name
    (``config/x.yaml``) is an example for the reader's own file."""
    if len(Path(path).stem) == 1:
        return True
    return any(ROOT.glob(path)) if "*" in path else (ROOT / path).exists()


@functools.lru_cache(maxsize=1)
def defined_names() -> frozenset[str]:
    """Top-level classes, functions and constants of our modules, every function and method
    of theirs, and our message types."""
    import ast
    import builtins

    names = {p.stem for p in (ROOT / "msg").rglob("*.msg")} | set(dir(builtins))
    for path in module_files(inits=True).values():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        names |= {n.name for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
        for node in tree.body:
            if isinstance(node, ast.ClassDef):
                names.add(node.name)
            elif isinstance(node, ast.Assign):
                names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
    for name, module in OUTSIDE_NAMES.items():
        if hasattr(importlib.import_module(module), name):
            names.add(name)
    return frozenset(names)


def stale_names(text: str, stems: dict[str, list[str]], params: set[str], py_names: set[str],
                defined: frozenset[str] | None = None) -> list[str]:
    stale = []
    defined = defined_names() if defined is None else defined
    for line in text.splitlines():
        for name in FULL_NAME.findall(line):
            if name.rsplit(".", 1)[-1] not in FILE_SUFFIXES and not resolves(name):
                stale.append(name)
        for stem, attr in QUALIFIED.findall(line):
            if attr in FILE_SUFFIXES or f"{stem}.{attr}" in params or stem in PACKAGES:
                continue
            if stem in stems and not any(resolves(f"{mod}.{attr}") for mod in stems[stem]):
                stale.append(f"{stem}.{attr}")
            elif stem not in stems and attr[:1].isupper():
                stale.append(f"{stem}.{attr}")      # a class of a module that does not exist
        stale += [name for name in FILE_NAME.findall(line) if name not in py_names]
        stale += [path for path in REPO_PATH.findall(line) if not path_exists(path)]
        stale += [name for name in BARE_CLASS.findall(line) + BARE_PRIVATE.findall(line) if name not in defined]
    return stale


def architecture_table_stale(text: str) -> list[str]:
    """The package table: node class in ``<package>.node`` (or ``<package>.<x>_node``), core
    names in ``<package>``."""
    stale = []
    rows = [[c.strip() for c in ln.split("|")[1:-1]] for ln in text.splitlines() if ln.startswith("| `")]
    header = next(([c.strip() for c in ln.split("|")[1:-1]] for ln in text.splitlines()
                   if ln.startswith("| package | executable |")), None)
    assert header, "docs/architecture.md has its package table"
    cls_col = next(i for i, c in enumerate(header) if c.startswith("node class"))
    core_col = next(i for i, c in enumerate(header) if c.startswith("core"))
    for cells in rows:
        pkg = cells[0].strip("`")
        if pkg not in PACKAGES:
            continue
        node_modules = [m for m in module_stems_of(pkg) if m == "node" or m.endswith("_node")]
        for cls in re.findall(r"`(\w+)`", cells[cls_col]):
            stale += [] if any(resolves(f"{pkg}.{m}.{cls}") for m in node_modules) else [f"{pkg} node {cls}"]
        for name in re.findall(r"`([\w.]+)`", cells[core_col]):
            stale += [] if resolves(f"{pkg}.{name}") else [f"{pkg}.{name}"]
    return stale


@pytest.mark.parametrize("text, expected", [
    ("`ecolc_model.ego.EgoState` and `ecolc_eval.studies.oracle_replay`", []),
    ("the predictor's `cycle.PredictorCycle`", ["cycle.PredictorCycle"]),
    ("`ecolc_predictor.cycle.PredictorCycle`", ["ecolc_predictor.cycle.PredictorCycle"]),
    ("`plan_check.EgoState`, `ecolc_controller.plan_check.EgoState`",
     ["ecolc_controller.plan_check.EgoState", "plan_check.EgoState"]),
    ("`mpc.timeout_s` (a parameter), `sim.SumoSession`, `rclpy.node.Node`", []),
    ("`sumo_bridge.energy` and `src/sumo_bridge/sumo_bridge/energy.py`",
     ["sumo_bridge.energy", "src/sumo_bridge/sumo_bridge/energy.py"]),
    ("`src/ecolc_controller/ecolc_controller/mpc*.py`, `tests/unit/test_doc_names.py`, `spat_conv.py`", []),
    ("`src/ecolc_controller/mpc*.py`, --params-file config/x.yaml", ["src/ecolc_controller/mpc*.py"]),
    ("`no_such_module.py`, runs/<run>/bag", ["no_such_module.py"]),
    ("`TrueLaneChange` and `CellGrid` of `SumoSession`, `TrafficState`, `ValueError`", []),
    ("the old `GridSpec`, `SignalPlan` and `Truth`", ["GridSpec", "SignalPlan"]),
    ("the compiled `_safe_speed` and the bridge's `_advance`", ["_safe_speed"]),
])
def test_the_checks_tell_stale_names_from_current_ones(text, expected):
    assert stale_names(text, module_stems(), parameter_names(), tracked_py_names()) == expected


def test_every_name_in_the_docs_and_the_readme_exists():
    stems, params, py_names, defined = module_stems(), parameter_names(), tracked_py_names(), defined_names()
    stale = []
    for path in doc_files():
        # quoted output of a command (`error: node.param: ...`) names nodes, not modules
        text = QUOTED_ERROR.sub("", path.read_text(encoding="utf-8"))
        stale += [f"{path.relative_to(ROOT)}: {name}" for name in stale_names(text, stems, params, py_names, defined)]
    stale += [f"docs/architecture.md (package table): {name}"
              for name in architecture_table_stale((ROOT / "docs/architecture.md").read_text())]
    assert not stale, "the docs name modules, objects or files that do not exist:\n" + "\n".join(stale)


#: A docstring's cross reference with a full name (``:class:`~ecolc_model.ego.EgoState```).
ROLE = re.compile(r":(?:class|func|mod|meth|attr|data|exc):`~?([\w.]+)`")

#: Files whose references are rewritten with a change under way elsewhere; each entry goes
#: when that change lands (a new stale reference elsewhere still fails).
PENDING_REFERENCES: set = set()


def test_every_full_cross_reference_in_the_docstrings_exists():
    stale = []
    for path in module_files(inits=True).values():
        rel = path.relative_to(ROOT).as_posix()
        for lineno, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for name in ROLE.findall(line):
                if name.split(".")[0] in PACKAGES and not resolves(name) and rel not in PENDING_REFERENCES:
                    stale.append(f"{rel}:{lineno}: {name}")
    assert not stale, "docstrings refer to what does not exist where they say:\n" + "\n".join(stale)
