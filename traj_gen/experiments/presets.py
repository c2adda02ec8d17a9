"""Experiment presets: config/experiments/*.yaml, each a base request plus its bookkeeping.

    exp = load_experiment("biped_steady_2ms")      # a name, or a path to a preset file
    exp.request                                   # the PlanRequest every seed starts from

Thesis 3.2.6 / 6.3: k random seeds per experiment (5), each its own epsilon ladder.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from traj_gen.errors import InvalidRequest
from traj_gen.planning.prerequisites import prerequisite_requests
from traj_gen.request import PlanRequest

PRESET_KEYS = ("name", "thesis", "robot", "task", "params", "target_speed", "turn_angle", "N",
               "T", "friction", "mu", "seeds", "final_eps", "backend", "time_limit",
               "prerequisite", "description")



@dataclass
class Experiment:
    """A preset: the base request (seeds are run one per ladder) plus bookkeeping."""

    name: str
    request: PlanRequest
    thesis: dict[str, Any] = field(default_factory=dict)  # {section, reference}
    prerequisite: dict[str, Any] = field(default_factory=dict)  # overrides of prereq requests
    source: str = ""
    description: str = ""


    def prerequisites(self, request: PlanRequest | None = None) -> list[PlanRequest]:
        """The prerequisite requests of ``request`` (default: the preset's own), with the
        preset's ``prerequisite:`` overrides applied."""
        return prerequisite_requests(request or self.request, self.prerequisite)


PRESET_DIR = Path(__file__).resolve().parents[2] / "config" / "experiments"


def preset_path(name: str | Path) -> Path:
    """A preset file, or a preset name (``biped_turn_right45_2ms``) under config/experiments."""
    path = Path(name)
    if path.is_file():
        return path
    named = PRESET_DIR / f"{path.name.removesuffix('.yaml')}.yaml"
    if path.parent == Path(".") and named.is_file():
        return named
    known = sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))
    raise InvalidRequest("preset", f"no such preset file or name: {name}; names: {known}")


def _shown_path(path: Path) -> str:
    """A preset's path as results.json and the report show it: config/experiments/<name>.yaml
    for the package's own presets (not this machine's checkout path), else as given."""
    resolved = path.resolve()
    if resolved.parent == PRESET_DIR:
        return str(resolved.relative_to(PRESET_DIR.parents[1]))
    return str(path)


def load_experiment(path: str | Path) -> Experiment:
    """Read a preset YAML (config/experiments/*.yaml, by path or name); InvalidRequest names a
    bad key. A ``traj-gen plan`` preset (``request:`` and ``task:`` sections, e.g.
    monopod_hop.yaml) is read as an experiment of the same name."""
    path = preset_path(path)
    data = yaml.safe_load(path.read_text()) or {}
    if not isinstance(data, dict):
        raise InvalidRequest("experiment", f"{path}: the top level must be a mapping")
    if "request" in data:
        data = _plan_preset_as_experiment(data, path)
    unknown = sorted(set(data) - set(PRESET_KEYS))
    if unknown:
        raise InvalidRequest(unknown[0], f"unknown preset key in {path.name}; allowed: "
                             f"{list(PRESET_KEYS)}")
    extras = dict(data.get("params") or {})
    if "T" in data:
        extras["horizon"] = float(data["T"])
    fields = {"robot": data.get("robot", "biped"), "task": data.get("task"),
              "target_speed": data.get("target_speed"),
              "turn_angle": float(data.get("turn_angle", 0.0)),
              "friction": data.get("friction", "cone"), "mu": float(data.get("mu", 0.2)),
              "nodes": int(data.get("N", 50)), "seeds": list(data.get("seeds", [0])),
              "final_eps": float(data.get("final_eps", 1e-4)),
              "backend": data.get("backend", "auto"),
              "time_limit": float(data.get("time_limit", 0.0)), "extras": extras}
    if fields["task"] is None:
        raise InvalidRequest("task", f"{path.name} names no task")
    fields["max_seed_attempts"] = 1
    request = PlanRequest(**fields)
    return Experiment(name=str(data.get("name", path.stem)), request=request,
                      thesis=dict(data.get("thesis") or {}),
                      prerequisite=dict(data.get("prerequisite") or {}),
                      source=_shown_path(path), description=str(data.get("description", "")))


def _plan_preset_as_experiment(data: dict[str, Any], path: Path) -> dict[str, Any]:
    """A plan preset's ``request`` / ``task`` sections in the experiment preset's keys."""
    req, task = dict(data.get("request") or {}), dict(data.get("task") or {})
    unknown = sorted(set(data) - {"request", "task"})
    if unknown:
        raise InvalidRequest(unknown[0], f"unknown key beside request/task in {path.name}")
    renamed = {"nodes": "N"}
    out: dict[str, Any] = {"name": path.stem, "task": path.stem.replace("_", "-"),
                           "params": task}
    allowed = set(PRESET_KEYS) | set(renamed) | {"max_seed_attempts"}
    for key, value in req.items():
        if key not in allowed:
            raise InvalidRequest(f"request.{key}", f"allowed in {path.name}: "
                                 f"{sorted(allowed)}")
        if key != "max_seed_attempts":  # an experiment runs every seed, one ladder each
            out[renamed.get(key, key)] = value
    return out


