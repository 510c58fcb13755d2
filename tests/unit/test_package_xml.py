"""Every package's package.xml declares what its modules import.

The imports are read from the source (at any depth: a function-level import is still a
dependency), mapped to their rosdep keys, and each must be an ``exec_depend`` (or
``depend``) of the package. The keys follow rosdep's names where rosdep has the package
(``python3-numpy``, ``python3-filterpy-pip``) and its ``python3-<PyPI name>-pip`` form where
it has none yet (libsumo, mcap, distributed, eclipse-sumo, traci); the venv and the Docker
image install all of them from requirements.lock.
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.name for p in (ROOT / "src").iterdir() if (p / "package.xml").is_file())

#: Top-level import name -> rosdep key, for every third-party module the packages import.
ROSDEP_KEY = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "psutil": "python3-psutil",
    "filterpy": "python3-filterpy-pip",
    "mcap": "python3-mcap-pip",
    "distributed": "python3-distributed-pip",
    "dask": "python3-distributed-pip",
    "libsumo": "python3-libsumo-pip",
    "sumo": "python3-eclipse-sumo-pip",
    "traci": "python3-traci-pip",
    "numba": "python3-numba",
    "daqp": "python3-daqp-pip",
}

#: ROS packages imported under their own name (messages, client library, ament index).
ROS_PACKAGES = {"rclpy", "rcl_interfaces", "rosgraph_msgs", "builtin_interfaces", "diagnostic_msgs",
                "std_msgs", "ament_index_python", "ecolc_msgs"}


def imported_top_names(pkg: str) -> set[str]:
    names = set()
    for path in (ROOT / "src" / pkg / pkg).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                names.add(node.module.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != pkg}


def required_keys(imports: set[str]) -> tuple[set[str], set[str]]:
    """(rosdep keys the imports need, imports with no known key)."""
    keys, unknown = set(), set()
    for name in imports:
        if name in PACKAGES or name in ROS_PACKAGES:
            keys.add(name)
        elif name in ROSDEP_KEY:
            keys.add(ROSDEP_KEY[name])
        else:
            unknown.add(name)
    return keys, unknown


def declared_keys(pkg: str) -> set[str]:
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.iter(tag) if e.text}


def test_the_check_reads_imports_and_maps_them_to_keys():
    imports = imported_top_names("ecolc_estimator")
    assert {"filterpy", "numpy", "rclpy", "ecolc_model"} <= imports and "math" not in imports
    assert required_keys({"filterpy", "ecolc_model", "rclpy", "json_hack"}) == (
        {"python3-filterpy-pip", "ecolc_model", "rclpy"}, {"json_hack"})
    assert "python3-numpy" in declared_keys("ecolc_model")


def test_every_import_of_a_package_is_declared_in_its_package_xml():
    missing, unknown = [], []
    for pkg in PACKAGES:
        keys, unmapped = required_keys(imported_top_names(pkg))
        unknown += [f"{pkg}: import {name}" for name in sorted(unmapped)]
        missing += [f"src/{pkg}/package.xml: <exec_depend>{key}</exec_depend>"
                    for key in sorted(keys - declared_keys(pkg))]
    assert not unknown, "imports with no rosdep key in ROSDEP_KEY (add it):\n" + "\n".join(unknown)
    assert not missing, "package.xml lacks dependencies its modules import:\n" + "\n".join(missing)
