"""Trajectory <-> ROS 2 messages. The only module of traj_gen that builds message objects.

The content of every message is defined once, as plain dicts, by traj_gen.io.messages (the
MCAP writer encodes the same dicts); here they become message instances, generically, by
walking each message class's fields. The reverse direction reads a message back to dicts and
a PlanRequest message into the core's request mapping.
"""

from __future__ import annotations

import importlib
from typing import Any

import yaml

from traj_gen.errors import InvalidRequest
from traj_gen.io import messages as layout
from traj_gen.io.messages import Record
from traj_gen.trajectory import Trajectory

_CLASS_CACHE: dict[str, type] = {}


def message_class(type_name: str) -> type:
    """'pkg/msg/Type' -> the generated message class (ImportError if not installed)."""
    cached = _CLASS_CACHE.get(type_name)
    if cached is None:
        pkg, kind, name = type_name.split("/")
        cached = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
        _CLASS_CACHE[type_name] = cached
    return cached


def available(type_name: str) -> bool:
    try:
        message_class(type_name)
        return True
    except (ImportError, AttributeError):
        return False


def _element_class(slot_type: Any) -> type | None:
    """The class of a nested (or sequence-of-nested) field, from rosidl's SLOT_TYPES."""
    inner = getattr(slot_type, "value_type", slot_type)
    namespaces = getattr(inner, "namespaces", None)
    if not namespaces:
        return None
    return message_class("/".join([*namespaces, inner.name]))


def to_message(cls: type, data: dict[str, Any]) -> Any:
    """Build a message of class ``cls`` from a dict (missing fields keep their defaults)."""
    msg = cls()
    fields = list(cls.get_fields_and_field_types())
    slot_types = dict(zip(fields, cls.SLOT_TYPES, strict=True))
    for name, value in data.items():
        if name not in slot_types:
            raise KeyError(f"{cls.__name__} has no field {name!r}")
        nested = _element_class(slot_types[name])
        if nested is not None:
            if isinstance(value, list):
                value = [to_message(nested, v) for v in value]
            else:
                value = to_message(nested, value)
        setattr(msg, name, value)
    return msg


def to_dict(msg: Any) -> Any:
    """A message (or a list of them) as nested dicts and lists."""
    if hasattr(type(msg), "get_fields_and_field_types"):
        return {name: to_dict(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)):
        return [to_dict(v) for v in msg]
    if hasattr(msg, "tolist"):
        return msg.tolist()
    return msg


def record_message(record: Record) -> Any:
    return to_message(message_class(record.type_name), record.message)


def trajectory_messages(traj: Trajectory, stamp_ns: int, namespace: str,
                        trajectory_id: str = "", wall_time: float | None = None
                        ) -> list[Record]:
    """The records of a solution (dicts); publish them with :func:`record_message`."""
    return layout.trajectory_records(traj, stamp_ns, namespace, trajectory_id, wall_time)


# ----- requests -----

def request_from_message(msg: Any) -> dict[str, Any]:
    """traj_gen_msgs/msg/PlanRequest -> the core's request mapping (zero/empty kept as None).

    Raises InvalidRequest("extra_yaml", ...) when extra_yaml is not a YAML mapping.
    """
    def text(value: str) -> str | None:
        value = (value or "").strip()
        return value or None

    def number(value: float) -> float | None:
        return float(value) if value else None

    extras: dict[str, Any] = {}
    if msg.extra_yaml.strip():
        try:
            loaded = yaml.safe_load(msg.extra_yaml)
        except yaml.YAMLError as exc:
            raise InvalidRequest("extra_yaml", f"not valid YAML: {exc}") from None
        if not isinstance(loaded, dict):
            raise InvalidRequest("extra_yaml", "must be a YAML mapping, e.g. '{flight_time: 0.15}'")
        extras = loaded
    return {
        "robot": text(msg.robot),
        "task": text(msg.task),
        "target_speed": number(msg.target_speed),
        "turn_angle": number(msg.turn_angle),
        "friction": text(msg.friction),
        "mu": number(msg.mu),
        "nodes": int(msg.nodes) or None,
        "seeds": [int(s) for s in msg.seeds] or None,
        "final_eps": number(msg.final_eps),
        "time_limit": number(msg.time_limit),
        "backend": text(msg.backend),
        "extras": extras,
    }


def stage_message(stage: Any, seed: int = 0, stage_count: int = 0, elapsed: float = 0.0) -> Any:
    """traj_gen_msgs/msg/StageStats from the core's StageStats."""
    data = layout.stage_dict(stage, seed=seed, stage_count=stage_count, elapsed=elapsed)
    return to_message(message_class("traj_gen_msgs/msg/StageStats"), data)


def solve_stats_message(traj: Trajectory, wall_time: float | None = None) -> Any:
    data = layout.solve_stats_dict(traj, wall_time)
    return to_message(message_class("traj_gen_msgs/msg/SolveStats"), data)
