"""ros2msg schema text for MCAP channels, composed from the installed .msg files.

A ROS 2 MCAP schema (encoding "ros2msg") is the message definition followed by the definition
of every nested type, each after a line of 80 "=" and a ``MSG: pkg/Type`` header, exactly as
rosbag2 writes it. The .msg files are read from ``<prefix>/share/<pkg>/msg/<Type>.msg`` for
every prefix on AMENT_PREFIX_PATH and the running interpreter's prefix (the venv), so no
message package is imported here.

A few types whose package may be missing from this environment (tf2_msgs is not among the
PyPI wheels) have their one-line definition built in, so files that Foxglove and rviz2 read
can still carry them.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

SEPARATOR = "=" * 80

# Upstream definitions (comments dropped) for packages that may not be installed.
_BUILTIN: dict[str, str] = {
    "tf2_msgs/msg/TFMessage": "geometry_msgs/TransformStamped[] transforms\n",
}

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}
_FIELD = re.compile(r"^\s*([A-Za-z_][\w/]*)(?:<=\d+)?(\[[^\]]*\])?\s+[A-Za-z_]\w*")


class SchemaNotFound(LookupError):
    """No .msg file for a type on any prefix searched."""


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    paths.append(Path(sys.prefix))
    seen: list[Path] = []
    for p in paths:
        if p not in seen:
            seen.append(p)
    return seen


def normalize(type_name: str) -> str:
    """'pkg/Type' or 'pkg/msg/Type' -> 'pkg/msg/Type'."""
    parts = type_name.split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    if len(parts) == 3 and parts[1] == "msg":
        return type_name
    raise ValueError(f"not a message type name: {type_name!r} (expected pkg/msg/Type)")


@functools.cache
def raw_definition(type_name: str) -> str:
    """The text of one .msg file (no nested definitions)."""
    full = normalize(type_name)
    pkg, _, name = full.split("/")
    for prefix in _prefixes():
        path = prefix / "share" / pkg / "msg" / f"{name}.msg"
        if path.is_file():
            return path.read_text()
    if full in _BUILTIN:
        return _BUILTIN[full]
    searched = ", ".join(str(p / "share" / pkg / "msg") for p in _prefixes())
    raise SchemaNotFound(f"no definition of {full} (searched {searched})")


def _dependencies(pkg: str, text: str) -> list[str]:
    """Nested message types named by the fields of one definition, in field order."""
    deps: list[str] = []
    for line in text.splitlines():
        line = line.split("#", 1)[0]
        match = _FIELD.match(line)
        if not match or "=" in line:  # "=" marks a constant, always of a primitive type
            continue
        base = match.group(1)
        if base in _PRIMITIVES:
            continue
        if "/" not in base:
            base = f"{pkg}/{base}"
        deps.append(normalize(base))
    return deps


@functools.cache
def msg_definition(type_name: str) -> str:
    """The full ros2msg schema text of ``type_name`` with every nested type embedded."""
    full = normalize(type_name)
    order: list[str] = []

    def visit(name: str) -> None:
        pkg = name.split("/")[0]
        for dep in _dependencies(pkg, raw_definition(name)):
            if dep not in order and dep != full:
                order.append(dep)
                visit(dep)

    visit(full)
    parts = [raw_definition(full).rstrip("\n")]
    for dep in order:
        pkg, _, name = dep.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{raw_definition(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"
