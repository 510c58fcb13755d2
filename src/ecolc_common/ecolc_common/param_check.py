"""Every parameter of a node checked at start (no rclpy import).

rclpy silently ignores a parameter override (``-p``, ``--params-file``, an in-process
``parameter_overrides``) whose name the node never declares, and it checks no ranges:
``-p cav_mod:=krauss`` would run the default mode, ``-p realtime_factor:=-2.0`` an
absurd pace. This module holds the checks every node runs once it has declared its
parameters (:func:`ecolc_common.node_util.check_node_parameters` feeds it):

* :func:`unknown_name_problems`: an override for a name the node does not declare,
  with the closest declared name;
* :func:`value_problems`: a value outside the node's schema
  (``config/schema/<node>.yaml``: ROS type, unit, ``min``/``max``, ``choices``);
* :func:`params_file_problems` and :func:`ros_args_problems`, before ``rclpy.init``:
  a ``--params-file`` that is missing, does not parse or is not shaped
  ``<node or /**>: {ros__parameters: {...}}``, and a ``-p NAME:=`` whose value bash
  swallowed (``-p x:=""`` without quotes).

Each problem is one text ``<node>: <parameter>: <what>``; :class:`ParameterError`
carries them (a :class:`ecolc_common.cli.UserError`: one ``error:`` line each, exit 2).
"""
from __future__ import annotations

import difflib
import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import yaml

from ecolc_common.checkout import project_root
from ecolc_common.cli import UserError

#: parameters rclpy declares itself or that are not the node's tunables
_RCLPY_NAMES = ("use_sim_time", "start_type_description_service")
TYPES = {
    "double": lambda v: isinstance(v, float),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "bool": lambda v: isinstance(v, bool),
    "string": lambda v: isinstance(v, str),
    "string_array": lambda v: isinstance(v, (list, tuple)) and all(isinstance(x, str) for x in v),
}
SCHEMA_FIELDS = frozenset({"type", "unit", "min", "max", "choices", "nan_allowed", "description"})


class ParameterError(UserError):
    """Parameters a node refuses to start with (one problem per line)."""


def schema_dir(root: Path | None = None) -> Path | None:
    """``config/schema`` of the checkout, if there is one."""
    root = root or project_root()
    path = root / "config" / "schema" if root else None
    return path if path is not None and path.is_dir() else None


def load_schemas(directory: Path | None = None) -> dict[str, dict]:
    """``{node name: {parameter: spec}}`` from every ``config/schema/*.yaml``."""
    directory = directory or schema_dir()
    out: dict[str, dict] = {}
    if directory is None:
        return out
    for path in sorted(directory.glob("*.yaml")):
        for node, params in (yaml.safe_load(path.read_text()) or {}).items():
            out[node] = params
    return out


def value_problems(node: str, params: Mapping[str, Any], schema: Mapping[str, Mapping]) -> list[str]:
    """Each of ``params`` that its schema entry does not allow (type, NaN, range,
    choices); a parameter without an entry is reported as not in the schema."""
    found = []
    for key, value in params.items():
        spec = schema.get(key)
        if spec is None:
            found.append(f"{node}.{key}: not in the schema")
            continue
        if not TYPES[spec["type"]](value):
            found.append(f"{node}.{key}: {value!r} is not a {spec['type']}")
            continue
        if isinstance(value, float) and math.isnan(value):
            if not spec.get("nan_allowed"):
                found.append(f"{node}.{key}: NaN not allowed")
            continue
        if "min" in spec and not spec["min"] <= value <= spec["max"]:
            found.append(f"{node}.{key}: {value} is out of range [{spec['min']}, {spec['max']}]")
        if "choices" in spec and value not in spec["choices"]:
            found.append(f"{node}.{key}: {value!r} is not one of {spec['choices']}")
    return found


def closest_name(name: str, names: Iterable[str]) -> str | None:
    """The declared name most like ``name`` (difflib's ratio), None if there are none."""
    names = sorted(names)
    best = difflib.get_close_matches(name, names, n=1, cutoff=0.0)
    return best[0] if best else None


def unknown_name_problems(node: str, override_names: Iterable[str], declared: Iterable[str]) -> list[str]:
    """Overrides for names the node does not declare (``qos_overrides.*`` are rclpy's)."""
    declared = [d for d in declared if d not in _RCLPY_NAMES]
    found = []
    for name in sorted(set(override_names) - set(declared) - set(_RCLPY_NAMES)):
        if name.startswith("qos_overrides."):
            continue
        near = closest_name(name, declared)
        found.append(f"{node}.{name}: unknown parameter" + (f"; closest valid name: {near}" if near else ""))
    return found


def node_problems(node: str, declared: Mapping[str, Any], override_names: Iterable[str],
                  schemas: Mapping[str, Mapping] | None = None) -> list[str]:
    """Unknown override names, then every declared value the node's schema refuses (a
    node without a schema gets the name check only)."""
    schemas = load_schemas() if schemas is None else schemas
    found = unknown_name_problems(node, override_names, declared)
    schema = schemas.get(node)
    if schema:
        found += value_problems(node, {k: v for k, v in declared.items() if k in schema}, schema)
    return found


def _node_entries(doc: Any, where: str, found: list[str]) -> None:
    """Check a params file's mapping: ``name: {ros__parameters: {...}}`` or a namespace
    level ``ns: {name: {...}}``."""
    if not isinstance(doc, dict) or not doc:
        found.append(f"{where}: expected a mapping of node names (or /**) to {{ros__parameters: ...}}")
        return
    for key, body in doc.items():
        here = f"{where}: {key}"
        if not isinstance(body, dict):
            found.append(f"{here}: expected {{ros__parameters: ...}}, got {type(body).__name__}")
        elif "ros__parameters" in body:
            if not isinstance(body["ros__parameters"], dict):
                found.append(f"{here}: ros__parameters must be a mapping of parameter names to values")
            extra = sorted(set(body) - {"ros__parameters"})
            if extra:
                found.append(f"{here}: unexpected key(s) {', '.join(map(str, extra))} beside ros__parameters")
        elif all(isinstance(v, dict) for v in body.values()) and body:
            _node_entries(body, here, found)
        else:
            found.append(f"{here}: no ros__parameters (expected {key}: {{ros__parameters: {{name: value}}}})")


def params_file_problems(path: str | Path) -> list[str]:
    """A ``--params-file`` that is missing, unreadable, does not parse or is shaped wrong."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        return [f"{path}: params file: {exc.strerror or exc}"]
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f"line {mark.line + 1}: " if mark is not None else ""
        return [f"{path}: {line}params file does not parse: {getattr(exc, 'problem', None) or exc}"]
    found: list[str] = []
    _node_entries(doc, str(path), found)
    return found


def ros_args_problems(argv: Sequence[str] | None) -> list[str]:
    """Problems of the ``--ros-args`` parameter arguments rcl would stop on with a
    traceback: params files (:func:`params_file_problems`) and ``-p NAME:=`` with
    nothing after ``:=`` (bash ate the quotes of ``""``)."""
    found: list[str] = []
    args = list(argv or [])
    in_ros = False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(args):
            found += params_file_problems(args[i + 1])
        elif in_ros and arg in ("-p", "--param") and i + 1 < len(args):
            name, sep, value = args[i + 1].partition(":=")
            if not sep:
                found.append(f"-p {args[i + 1]}: expected NAME:=VALUE")
            elif value == "":
                found.append(f"-p {name}:= has no value (bash drops the quotes of \"\"): "
                             f"write -p '{name}:=\"\"' for an empty string")
    return found
