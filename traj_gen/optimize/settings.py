"""Where the optimizer's yaml defaults live (config/solver.yaml, config/experiments/*.yaml).

Search order: $TRAJ_GEN_CONFIG, the source tree's config/ (next to the package), the
installed share/traj_gen/config. Missing files mean built-in defaults (the dataclasses).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import yaml


def config_dirs() -> list[Path]:
    dirs = []
    if os.environ.get("TRAJ_GEN_CONFIG"):
        dirs.append(Path(os.environ["TRAJ_GEN_CONFIG"]))
    dirs.append(Path(__file__).resolve().parents[2] / "config")
    dirs.append(Path(sys.prefix) / "share" / "traj_gen" / "config")
    return dirs


def load_yaml(relative: str) -> dict[str, Any]:
    """The first config/<relative> found, parsed; {} if none exists."""
    for d in config_dirs():
        path = d / relative
        if path.is_file():
            data = yaml.safe_load(path.read_text()) or {}
            if not isinstance(data, dict):
                raise ValueError(f"{path}: top level must be a mapping")
            return data
    return {}


def solver_settings() -> dict[str, Any]:
    return load_yaml("solver.yaml")


def experiment_preset(name: str) -> dict[str, Any]:
    return load_yaml(f"experiments/{name.replace('-', '_')}.yaml")
