"""The project's Python modules for the repository tests: every ``.py`` file under
``src/<package>/<package>/``, subpackages included, by its dotted module name."""
from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def packages() -> list[str]:
    """The ROS packages of src/ (a folder with a package.xml)."""
    return sorted(p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file())


def module_name(path: Path) -> str:
    """``src/ecolc_eval/ecolc_eval/runner/cache.py`` -> ``ecolc_eval.runner.cache``; a package's
    ``__init__.py`` is the package itself."""
    parts = path.relative_to(ROOT / "src").with_suffix("").parts[1:]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_files(package: str | None = None, inits: bool = False) -> dict[str, Path]:
    """Dotted module name -> file, for one package or all, in name order; ``inits``: with the
    (sub)packages' ``__init__.py``."""
    out = {}
    for pkg in [package] if package else packages():
        for path in sorted((ROOT / "src" / pkg / pkg).rglob("*.py")):
            if "__pycache__" in path.parts or (path.stem == "__init__" and not inits):
                continue
            out[module_name(path)] = path
    return dict(sorted(out.items()))
