"""ecolc_common's docstring is its index: it lists every module, and the modules it calls
pure helpers without ROS import neither rclpy nor a message package (the rclpy-free cores
import them)."""
from __future__ import annotations

import ast
import re
from pathlib import Path

import ecolc_common

ROOT = Path(__file__).resolve().parents[2]
PKG_DIR = ROOT / "src" / "ecolc_common" / "ecolc_common"
ROS_IMPORTS = {"rclpy", "ecolc_msgs", "diagnostic_msgs", "builtin_interfaces", "rosgraph_msgs", "std_msgs"}


def listed(section_start: str) -> list[str]:
    doc = ecolc_common.__doc__
    section = doc[doc.index(section_start):].split("\n\n")[1]
    return re.findall(r"^- ``(\w+)``", section, re.MULTILINE)


def imports_of(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module.split(".")[0])
    return names


def test_the_docstring_lists_every_module_once():
    modules = sorted(p.stem for p in PKG_DIR.glob("*.py") if p.stem != "__init__")
    in_doc = re.findall(r"^- ``(\w+)``", ecolc_common.__doc__, re.MULTILINE)
    assert sorted(in_doc) == modules


def test_the_pure_helpers_import_no_ros():
    pure = listed("Pure helpers without ROS")
    assert {"schedule", "source_gate"} <= set(pure)
    for name in pure:
        assert not imports_of(PKG_DIR / f"{name}.py") & ROS_IMPORTS, name
