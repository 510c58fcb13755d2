"""One import path per name: a project class, function or constant is imported from the
module that defines it, never through a module that only imported it itself (no
re-exports), and no ``__all__`` lists an imported name."""
from __future__ import annotations

import ast
from pathlib import Path

from helpers.source_modules import module_files, module_name

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file()}

def project_modules() -> dict[str, Path]:
    """Every module of src/, subpackages and their ``__init__`` included (a package that
    imports a name would be a second path to it too)."""
    return module_files(inits=True)


def imported_names(path: Path, module: str) -> dict[str, str]:
    """Name -> the project module it is imported from, for the top-level imports of ``path``."""
    names = {}
    pkg = module if path.stem == "__init__" else module.rsplit(".", 1)[0]
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.ImportFrom) and node.module:
            source = f"{pkg}.{node.module}" if node.level else node.module
            if source.split(".")[0] in PACKAGES:
                names |= {a.asname or a.name: source for a in node.names}
    return names


def dunder_all(path: Path) -> list[str]:
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "__all__" for t in node.targets):
            return [ast.literal_eval(e) for e in node.value.elts]
    return []


def importing_files() -> list[Path]:
    return sorted(p for d in ("src", "tests", "bench", "tools") for p in (ROOT / d).rglob("*.py"))


def test_no_module_imports_a_name_through_a_module_that_only_imported_it():
    modules = project_modules()
    imported = {m: imported_names(p, m) for m, p in modules.items()}
    assert imported["sumo_bridge.records"]["SpatInfo"] == "ecolc_model.signal"
    offenders = []
    for path in importing_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ImportFrom) or not node.module:
                continue
            source = node.module
            if node.level:
                source = f"{module_name(path.parent / '__init__.py')}.{node.module}"   # src/ only
            for alias in node.names:
                home = imported.get(source, {}).get(alias.name)
                if home is not None:
                    offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}: {alias.name} from {source} "
                                     f"(defined in {home})")
    assert not offenders, "import these from where they are defined:\n" + "\n".join(offenders)


def test_no_dunder_all_lists_an_imported_name():
    offenders = []
    for module, path in project_modules().items():
        own_imports = imported_names(path, module)
        offenders += [f"{module}.__all__: {name}" for name in dunder_all(path) if name in own_imports]
    assert not offenders, "__all__ re-exports imported names:\n" + "\n".join(offenders)


def test_no_module_gives_a_class_or_function_of_ours_a_second_name():
    """An alias (``PrecedingPrediction = PrecedingTrajectory``) is a second path to one type."""
    files = sorted(module_files(inits=True).values())
    trees = {p: ast.parse(p.read_text(encoding="utf-8")) for p in files}
    ours = {n.name for t in trees.values() for n in t.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    aliases = []
    for path, tree in trees.items():
        for node in tree.body:
            if isinstance(node, (ast.Assign, ast.AnnAssign)) and node.value is not None:
                targets = node.targets if isinstance(node, ast.Assign) else [node.target]
                value = node.value
                name = value.id if isinstance(value, ast.Name) else getattr(value, "attr", None)
                if name in ours and all(isinstance(t, ast.Name) for t in targets):
                    aliases += [f"{path.relative_to(ROOT)}:{node.lineno}: {t.id} = {name}" for t in targets]
    assert not aliases, "one name per type:\n" + "\n".join(aliases)
