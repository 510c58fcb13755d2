"""The node graph's one registry: ``launch/ecolc.launch.yaml`` (ROS 2 YAML launch format).

Native ROS 2 users run the file with ``ros2 launch``; in the venv ``tools/launch``
starts the same nodes as processes, and the in-process runs (``run_graph``: demo,
tests, evaluation), the open-loop replay, the benchmarks and ``tools/gen_config.py``
take their node list from it. This module reads the file without ROS (no rclpy
import at module level): the subset of the format the file uses —

* ``arg`` (``name``, ``default``, ``description``);
* ``node`` (``pkg``, ``exec``, ``name``, ``namespace``, ``if``/``unless``,
  ``on_exit: shutdown``, ``param`` entries ``{from: FILE}`` or ``{name, value}``,
  ``remap`` entries ``{from, to}``, ``ros_args``);
* substitutions ``$(var NAME)``, ``$(dirname)``, ``$(env NAME [DEFAULT])``,
  ``$(find-pkg-share PKG)``.

Values of ``{name, value}`` parameters are typed as ``ros2 launch`` types them (YAML
rules: ``true`` is a bool, ``10.0`` a double, ``.nan`` NaN, anything else a string).
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping

import yaml

from ecolc_common.cli import UserError

__all__ = ["LAUNCH_FILE", "LaunchNode", "LaunchDescription", "LaunchError", "load_launch", "node_class",
           "entry_module", "check_horizon", "launch_value", "file_params", "resolved_params", "vehicle_node_names"]

def _checkout() -> Path:
    from ecolc_common.checkout import project_root

    return project_root() or Path(__file__).resolve().parents[3]


#: The repository's launch file (``$ECOLC_ROOT/launch/...`` in an installed workspace).
LAUNCH_FILE = _checkout() / "launch" / "ecolc.launch.yaml"
_SUBST = re.compile(r"\$\(([a-z-]+)((?:\s+[^()\s]+)*)\s*\)")


class LaunchError(UserError):
    """The launch file or an argument given to it is invalid."""


_YAML_CACHE: dict = {}


def _read_yaml(path: Path) -> Any:
    """``yaml.safe_load`` of the file, parsed once per content version (path, size and
    modification time): an evaluation worker reads the launch and parameter files for
    every run. A copy is returned, so callers may change it. OSError if unreadable."""
    import copy

    st = os.stat(path)
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _YAML_CACHE:
        _YAML_CACHE[key] = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    return copy.deepcopy(_YAML_CACHE[key])


def launch_value(text: Any) -> Any:
    """A parameter value as ``ros2 launch`` (and ``-p name:=value``) types it."""
    if not isinstance(text, str):
        return text
    if text == "":
        return ""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return text
    return value if isinstance(value, (bool, int, float, str, list)) else text


@dataclass
class LaunchNode:
    """One ``node`` action with its substitutions resolved."""
    pkg: str
    exec: str
    name: str
    namespace: str = ""
    param_files: list = field(default_factory=list)     # Path of each ``{from: FILE}``, in order
    params: dict = field(default_factory=dict)           # ``{name, value}`` entries, typed
    remaps: list = field(default_factory=list)           # (from, to)
    ros_args: list = field(default_factory=list)
    shutdown_on_exit: bool = False

    def ros_arguments(self, extra_params: Mapping[str, Any] | None = None) -> list[str]:
        """``--ros-args`` of this node as ``ros2 launch`` would pass them (node name,
        parameter files, then parameters, then remappings)."""
        args = ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        for path in self.param_files:
            args += ["--params-file", str(path)]
        for key, value in {**self.params, **(extra_params or {})}.items():
            args += ["-p", f"{key}:={_param_text(value) if value != '' else chr(34) * 2}"]
        for src, dst in self.remaps:
            args += ["-r", f"{src}:={dst}"]
        return args + list(self.ros_args)


@dataclass
class LaunchDescription:
    path: Path
    args: dict            # name -> value used (default or given)
    declared: dict        # name -> (default, description)
    nodes: list           # LaunchNode of every node whose condition holds

    def node(self, name: str) -> LaunchNode | None:
        return next((n for n in self.nodes if n.name == name), None)


def _param_text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and math.isnan(value):
        return ".nan"
    return str(value)


def _substitute(text: Any, args: Mapping[str, str], path: Path, where: str) -> Any:
    if not isinstance(text, str):
        return text

    def one(match: re.Match) -> str:
        kind, rest = match.group(1), match.group(2).split()
        if kind == "var":
            if not rest or rest[0] not in args:
                raise LaunchError(f"{path}: {where}: $(var {' '.join(rest)}) names no declared arg")
            return str(args[rest[0]])
        if kind == "dirname":
            return str(path.parent)
        if kind == "env":
            return os.environ.get(rest[0], rest[1] if len(rest) > 1 else "") if rest else ""
        if kind == "find-pkg-share":
            from ament_index_python.packages import get_package_share_directory

            return get_package_share_directory(rest[0])
        raise LaunchError(f"{path}: {where}: substitution $({kind}) is not supported here")

    return _SUBST.sub(one, text)


def _truth(value: Any, path: Path, where: str) -> bool:
    text = str(value).strip().lower()
    if text in ("true", "1"):
        return True
    if text in ("false", "0"):
        return False
    raise LaunchError(f"{path}: {where}: condition {value!r} is neither true nor false")


def load_launch(path: str | os.PathLike | None = None, args: Mapping[str, Any] | None = None) -> LaunchDescription:
    """Read the launch file with the given ``args`` (``name -> value``; every name must be
    declared) and return the nodes whose ``if``/``unless`` holds."""
    path = Path(path or LAUNCH_FILE).resolve()
    try:
        doc = _read_yaml(path)
    except OSError as exc:
        raise LaunchError(f"{path}: cannot read launch file: {exc.strerror or exc}") from exc
    if not isinstance(doc, Mapping) or not isinstance(doc.get("launch"), list):
        raise LaunchError(f"{path}: launch: expected a list of actions under 'launch'")
    declared, given = {}, dict(args or {})
    for action in doc["launch"]:
        if isinstance(action, Mapping) and "arg" in action:
            a = action["arg"]
            declared[str(a["name"])] = (str(a.get("default", "")), str(a.get("description", "")))
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise LaunchError(problems=[f"{path}: {name}: not an argument of this launch file; arguments: "
                                    f"{', '.join(declared)}" for name in unknown])
    values = {name: (_param_text(given[name]) if name in given else default)
              for name, (default, _) in declared.items()}
    nodes = []
    for i, action in enumerate(doc["launch"]):
        if not (isinstance(action, Mapping) and "node" in action):
            continue
        spec = action["node"]
        where = f"launch[{i}].node"
        sub = lambda v, w=where: _substitute(v, values, path, w)   # noqa: E731
        if "if" in spec and not _truth(sub(spec["if"]), path, f"{where}.if"):
            continue
        if "unless" in spec and _truth(sub(spec["unless"]), path, f"{where}.unless"):
            continue
        node = LaunchNode(pkg=sub(spec["pkg"]), exec=sub(spec["exec"]), name=sub(spec.get("name", spec["exec"])),
                          namespace=sub(spec.get("namespace", "")),
                          shutdown_on_exit=str(spec.get("on_exit", "")) == "shutdown",
                          ros_args=str(sub(spec.get("ros_args", ""))).split())
        for j, entry in enumerate(spec.get("param") or []):
            if "from" in entry:
                node.param_files.append(Path(sub(entry["from"])).resolve())
            else:
                node.params[str(entry["name"])] = launch_value(sub(entry["value"], f"{where}.param[{j}]"))
        for entry in spec.get("remap") or []:
            node.remaps.append((sub(entry["from"]), sub(entry["to"])))
        nodes.append(node)
    return LaunchDescription(path=path, args=values, declared=declared, nodes=nodes)


def _flatten(values: Mapping, prefix: str = "") -> dict:
    flat = {}
    for key, value in values.items():
        if isinstance(value, Mapping):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def file_params(node: LaunchNode) -> dict:
    """The parameters the ``{from: FILE}`` files give ``node`` (its own section and
    ``/**``; nested keys joined with ``.``), in file order, as ROS reads them."""
    params = {}
    for path in node.param_files:
        try:
            doc = _read_yaml(Path(path)) or {}
        except OSError as exc:
            raise LaunchError(f"{path}: cannot read parameter file: {exc.strerror or exc}") from exc
        for key in ("/**", node.name, f"/{node.name}"):
            section = doc.get(key) if isinstance(doc, Mapping) else None
            if isinstance(section, Mapping) and isinstance(section.get("ros__parameters"), Mapping):
                params.update(_flatten(section["ros__parameters"]))
    return params


def resolved_params(node: LaunchNode) -> dict:
    """Every parameter the launch gives ``node``: its files, then its ``{name, value}`` entries."""
    return {**file_params(node), **node.params}


def vehicle_node_names(path: str | os.PathLike | None = None) -> list[str]:
    """Names of the vehicle-side nodes: those the ``vehicle_nodes`` argument switches."""
    on = [n.name for n in load_launch(path, {"vehicle_nodes": True}).nodes]
    off = {n.name for n in load_launch(path, {"vehicle_nodes": False}).nodes}
    return [name for name in on if name not in off]


def entry_module(pkg: str, exe: str) -> str:
    """The module of executable ``exe`` of package ``pkg`` (its console-script entry point)."""
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        points = distribution(pkg).entry_points
    except PackageNotFoundError:
        raise LaunchError(f"{pkg}: package not installed (make setup)") from None
    for point in points:
        if point.group == "console_scripts" and point.name == exe:
            return point.value.split(":")[0]
    raise LaunchError(f"{pkg}: no executable '{exe}'")


def node_class(node: LaunchNode):
    """The rclpy node class the executable of ``node`` runs (the one ``Node`` subclass its
    module defines), for in-process graphs."""
    import importlib

    from rclpy.node import Node

    module = importlib.import_module(entry_module(node.pkg, node.exec))
    classes = [c for c in vars(module).values()
               if isinstance(c, type) and issubclass(c, Node) and c.__module__ == module.__name__]
    if len(classes) != 1:
        raise LaunchError(f"{node.pkg}: {node.exec}: {module.__name__} defines {len(classes)} node classes, not one")
    return classes[0]


def check_horizon(values: Iterable[tuple[str, float]], source: str) -> float:
    """The one horizon [s] that the predictor and the controller share: every
    ``(node, horizon_s)`` given must be the same value, else a :class:`LaunchError`
    naming both (a silent desync of prediction and plan is never started)."""
    values = [(n, float(v)) for n, v in values]
    if values and any(abs(v - values[0][1]) > 1e-9 for _, v in values):
        text = ", ".join(f"{n} {v:g} s" for n, v in values)
        raise LaunchError(f"{source}: horizon_s: the predictor and the controller must share one horizon; got {text}")
    return values[0][1] if values else math.nan
