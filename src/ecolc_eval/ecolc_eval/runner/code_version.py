"""A hash of the source code a run depends on, so that a code change invalidates cached runs.

Which code? The project's Python packages (named ``ecolc_*`` or ``sumo_bridge``) that a
controller's run imports: the root packages of :data:`ROOT_PACKAGES` plus, transitively,
every project package their sources import (``import x`` / ``from x import``, found with
:mod:`ast`, lazy imports inside functions included). Modules imported by name at run
time (``run_graph`` loads the vehicle nodes with ``importlib``) are covered by listing
their packages among the controller's roots. The files hashed
are the text sources of each package directory (``.py`` and data files such as
``.yaml``); compiled files are left out so that a rebuild of identical sources keeps the
hash. Packages are located through the import system, so this works both with the
colcon symlink install (sources under ``src/``) and with a copied install.

The granularity is the package: a change anywhere in ``ecolc_controller`` (which the
bridge imports for its energy model) invalidates the ``krauss`` runs too. The exception
is this evaluation package, of which only the modules that one run imports
(:data:`ENTRY_MODULES`) count. That reruns
some runs needlessly but never reuses a result the current code would not reproduce.
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import re
from functools import lru_cache
from pathlib import Path

#: Packages of the project: the only ones whose code is hashed.
PROJECT_PACKAGE = re.compile(r"(ecolc_\w+|sumo_bridge)")

#: Files of a package directory that count as its source.
SOURCE_SUFFIXES = (".py", ".yaml", ".yml", ".json", ".msg", ".csv", ".txt", ".xml")

_COMMON_ROOTS = ("ecolc_eval", "ecolc_system", "sumo_bridge")
_VEHICLE_ROOTS = ("ecolc_estimator", "ecolc_predictor", "ecolc_controller")

#: Packages of which only the modules a run imports count, from this entry module on.
#: The evaluation package's sweep, table, figure and report code shapes no run's result:
#: editing it keeps the cache.
ENTRY_MODULES = {"ecolc_eval": "ecolc_eval.runner.single_run"}

#: Packages each controller's run starts from; their imports are followed.
ROOT_PACKAGES = {
    "krauss": _COMMON_ROOTS,
    "glosa": _COMMON_ROOTS,
    "eco-nolc": _COMMON_ROOTS + _VEHICLE_ROOTS,
    "eco-lc": _COMMON_ROOTS + _VEHICLE_ROOTS,
    "eco-oracle": _COMMON_ROOTS + _VEHICLE_ROOTS,
}


def package_dir(name: str) -> Path | None:
    """The (symlink-resolved) directory of the importable package ``name``, or None."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    return Path(list(spec.submodule_search_locations)[0]).resolve()


def _source_files(directory: Path) -> list[Path]:
    return sorted(p for p in directory.rglob("*")
                  if p.is_file() and p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts)


def _imported_modules(source: str) -> set[str]:
    """Dotted names a Python source imports, anywhere in the file (``from a import b``
    gives ``a`` and ``a.b``, since ``b`` may be a module)."""
    try:
        tree = ast.parse(source)
    except SyntaxError:
        return set()
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


def _module_file(directory: Path, package: str, module: str) -> Path | None:
    """The file of ``module`` inside ``package`` (at ``directory``), if it is one of its own."""
    if not module.startswith(package + "."):
        return None
    relative = Path(*module.split(".")[1:])
    for candidate in (directory / relative.with_suffix(".py"),
                      directory / relative / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _entry_closure(directory: Path, package: str, entry: str) -> list[Path]:
    """The package's own modules that ``entry`` imports, transitively (and ``__init__``)."""
    files: set[Path] = set()
    todo = [directory / "__init__.py", _module_file(directory, package, entry)]
    while todo:
        path = todo.pop()
        if path is None or path in files or not path.is_file():
            continue
        files.add(path)
        todo.extend(_module_file(directory, package, m)
                    for m in _imported_modules(path.read_text(errors="replace")))
    return sorted(files)


@lru_cache(maxsize=None)
def _package_digest(name: str) -> tuple[str, frozenset[str]]:
    """(sha256 of the package's source files, project packages it depends on)."""
    directory = package_dir(name)
    if directory is None:
        return "absent", frozenset()
    if name in ENTRY_MODULES:
        files = _entry_closure(directory, name, ENTRY_MODULES[name])
    else:
        files = _source_files(directory)
    digest = hashlib.sha256()
    deps: set[str] = set()
    for path in files:
        data = path.read_bytes()
        digest.update(path.relative_to(directory).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(data).digest())
        if path.suffix == ".py":
            modules = _imported_modules(data.decode("utf-8", errors="replace"))
            deps |= {m.split(".")[0] for m in modules}
    deps = {d for d in deps if PROJECT_PACKAGE.fullmatch(d)} - {name}
    return digest.hexdigest(), frozenset(deps)


def involved_packages(roots: tuple[str, ...]) -> dict[str, str]:
    """Closure of ``roots`` under project imports: package name -> source digest."""
    found: dict[str, str] = {}
    todo = list(roots)
    while todo:
        name = todo.pop()
        if name in found:
            continue
        digest, deps = _package_digest(name)
        if digest == "absent" and name not in roots:
            continue   # imported inside a try/except for an optional package
        found[name] = digest
        todo.extend(sorted(deps - found.keys()))
    return dict(sorted(found.items()))


def code_version(controller: str) -> str:
    """sha256 over the sources of every project package a ``controller`` run involves."""
    roots = ROOT_PACKAGES.get(controller, _COMMON_ROOTS + _VEHICLE_ROOTS)
    digest = hashlib.sha256()
    for name, package_digest in involved_packages(roots).items():
        digest.update(f"{name}={package_digest}\n".encode())
    return digest.hexdigest()


def clear_cache() -> None:
    """Forget the digests computed so far (after editing sources in a long-lived process)."""
    _package_digest.cache_clear()
