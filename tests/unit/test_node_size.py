"""Nodes stay thin: every module under src/ that defines an ``rclpy.node.Node`` subclass
(found from the source, so a new node is covered without being listed here) has at
most ``MAX_NODE_LINES`` lines. The algorithms live in rclpy-free core modules; a node
converts messages, calls its core, publishes and reports diagnostics."""
from __future__ import annotations

import ast
from pathlib import Path

from helpers.source_modules import module_files

ROOT = Path(__file__).resolve().parents[2]
MAX_NODE_LINES = 250

#: Modules allowed more lines, each with its limit and why; an exemption whose module
#: shrank below MAX_NODE_LINES (or went away) fails, so that it is removed.
EXEMPT: dict[str, tuple[int, str]] = {
    "src/ecolc_bag/ecolc_bag/replay_node.py": (
        360, "the playback thread's control (start delay, the wait for subscribers, pause and resume, "
             "the acknowledgement of the tail) and the replay command line, with the user documentation "
             "of both; when each message is due is the rclpy-free ecolc_bag.playback"),
}


def node_classes(tree: ast.Module) -> list[str]:
    """Names of the classes in ``tree`` that derive from rclpy's ``Node`` (imported as
    ``from rclpy.node import Node [as X]`` at any depth, or written ``rclpy.node.Node``),
    directly or through another such class of the same module."""
    aliases = {a.asname or a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == "rclpy.node"
               for a in n.names if a.name == "Node"}
    found: list[str] = []
    classes = [n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)]
    changed = True
    while changed:
        changed = False
        for cls in classes:
            if cls.name in found:
                continue
            for base in cls.bases:
                name = ast.unparse(base)
                if name in aliases or name == "rclpy.node.Node" or name in found:
                    found.append(cls.name)
                    changed = True
                    break
    return found


def node_modules() -> dict[str, tuple[list[str], int]]:
    """Module path (relative to the repository) -> (its node classes, its line count)."""
    out = {}
    for path in module_files(inits=True).values():
        text = path.read_text(encoding="utf-8")
        classes = node_classes(ast.parse(text, str(path)))
        if classes:
            out[str(path.relative_to(ROOT))] = (classes, len(text.splitlines()))
    return out


def test_discovery_finds_the_nodes_of_every_package():
    found = {cls for classes, _ in node_modules().values() for cls in classes}
    assert {"SumoBridge", "EstimatorNode", "PredictorNode", "ControllerNode", "Recorder", "Replay",
            "V2VRelay", "LockstepFeeder"} <= found
    tree = ast.parse("import rclpy.node\nfrom rclpy.node import Node as N\n"
                     "class A(N): pass\nclass B(A): pass\nclass C(rclpy.node.Node): pass\nclass D: pass\n")
    assert sorted(node_classes(tree)) == ["A", "B", "C"]


def test_every_node_module_is_thin():
    modules = node_modules()
    too_long = []
    for module, (classes, lines) in modules.items():
        limit = EXEMPT.get(module, (MAX_NODE_LINES, ""))[0]
        if lines > limit:
            too_long.append(f"{module} ({', '.join(classes)}): {lines} lines > {limit}")
    assert not too_long, "node modules over their line limit (move the logic into a core module):\n" + \
        "\n".join(too_long)


def test_exemptions_are_still_needed():
    modules = node_modules()
    stale = [m for m in EXEMPT if m not in modules or modules[m][1] <= MAX_NODE_LINES]
    assert not stale, f"exemptions no longer needed (remove them): {stale}"
