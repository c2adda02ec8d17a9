"""Stage checkpoints: one seed's ladder saved after every solved stage, so that a solve that
is stopped, killed or out of time goes on from its last solved stage instead of from the
start.

A full-size ladder takes hours on a 2-core machine (the 4 m/s turn's seed 0: stages 0-6 in
1423 s, then 2569 s in stage 7), longer than a session or a client's patience. The file
holds what the next stage starts from: every variable's value, the warm start and T_max
(ladder.LadderState), the stages so far with their slack snapshots, and how the seed was
seeded. Resumed, the ladder runs only the stages after the saved one, from exactly that
point, so it takes the path the uninterrupted run would have taken (test_checkpoint.py).

A checkpoint is used only for the same problem, solved the same way: its ``key`` hashes the
request (without the search fields), the ladder, seeding and coarse-start settings, and the
seed; the variables must match in number. Otherwise it is ignored, and the reason is in the
trajectory's ``request["checkpoint"]``.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends import WarmStart
from traj_gen.optimize.ladder import LadderState
from traj_gen.request import PlanRequest
from traj_gen.trajectory import StageStats

FORMAT = 1
# Request fields that choose how to search, not what is solved (runner.SEARCH_FIELDS,
# without the backend: another solver takes another path from the same point).
_SEARCH = ("seeds", "max_seed_attempts", "time_limit")
_WARM_PARTS = ("x", "lam_x", "lam_g")
_HISTORY = "history__"


@dataclass
class Checkpoint:
    key: str
    seed: int
    state: LadderState
    values: np.ndarray  # every Pyomo variable's value, model order; nan = no value
    history: list[dict[str, np.ndarray]]  # node_extras after each solved stage
    seeding: dict[str, Any]
    coarse_start: dict[str, Any] | None
    elapsed_s: float  # the planner's time on this seed up to the checkpoint

    @property
    def last_stage(self) -> StageStats:
        return self.state.stages[-1]


def checkpoint_key(request: PlanRequest, seed: int, settings: dict[str, Any]) -> str:
    """16 hex digits: the problem (``request`` without its search fields), the seed and the
    planner ``settings`` (the ladder, seeding and coarse start it runs)."""
    data = {"format": FORMAT, "seed": int(seed), "settings": settings,
            "request": {k: v for k, v in request.to_dict().items() if k not in _SEARCH}}
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), default=_plain)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    # numpy values in full (str() would elide a long array's middle)
    return value.tolist() if hasattr(value, "tolist") else str(value)


def variable_values(model: pe.ConcreteModel) -> np.ndarray:
    return np.array([np.nan if v.value is None else float(v.value)
                     for v in model.component_data_objects(pe.Var, descend_into=True)])


def restore_values(model: pe.ConcreteModel, values: np.ndarray) -> None:
    variables = list(model.component_data_objects(pe.Var, descend_into=True))
    if len(variables) != len(values):
        raise ValueError(f"the checkpoint holds {len(values)} variables, the model "
                         f"{len(variables)}")
    for v, val in zip(variables, values, strict=True):
        v.set_value(None if np.isnan(val) else float(val), skip_validation=True)


def save_checkpoint(path: str | Path, ckpt: Checkpoint) -> None:
    """Write ``ckpt`` to ``path`` (an .npz) atomically: a kill leaves the previous one."""
    path = Path(path)
    st = ckpt.state
    meta = {"format": FORMAT, "key": ckpt.key, "seed": ckpt.seed,
            "stages": [asdict(s) for s in st.stages], "t_max": st.t_max,
            "fallbacks": st.fallbacks, "earlier": st.earlier,
            "warm": [] if st.warm is None else
            [k for k in _WARM_PARTS if getattr(st.warm, k) is not None],
            "seeding": ckpt.seeding, "coarse_start": ckpt.coarse_start,
            "elapsed_s": ckpt.elapsed_s, "history_stages": len(ckpt.history)}
    arrays = {"values": ckpt.values}
    for k in meta["warm"]:
        arrays[f"warm_{k}"] = np.asarray(getattr(st.warm, k), dtype=float)
    for i, snap in enumerate(ckpt.history):
        arrays.update({f"{_HISTORY}{i}__{name}": a for name, a in snap.items()})
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez_compressed(f, meta=np.array(json.dumps(meta, default=_plain)), **arrays)
        f.flush()
        os.fsync(f.fileno())
    tmp.replace(path)


def read_meta(path: str | Path) -> dict[str, Any] | None:
    """The checkpoint's metadata (its key, seed, stages...), or None if it cannot be read."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return json.loads(str(data["meta"]))
    except (OSError, ValueError, KeyError):
        return None


def load_checkpoint(path: str | Path) -> Checkpoint:
    """Raises ValueError when the file is not a checkpoint of this format."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        if meta.get("format") != FORMAT:
            raise ValueError(f"{path}: checkpoint format {meta.get('format')}, not {FORMAT}")
        warm = None
        if meta["warm"]:
            parts = {k: np.array(data[f"warm_{k}"]) if k in meta["warm"] else None
                     for k in _WARM_PARTS}
            warm = WarmStart(**parts)
        history = [{name[len(f"{_HISTORY}{i}__"):]: np.array(data[name])
                    for name in data.files if name.startswith(f"{_HISTORY}{i}__")}
                   for i in range(meta["history_stages"])]
        values = np.array(data["values"])
    state = LadderState([StageStats(**s) for s in meta["stages"]], warm, meta["t_max"],
                        int(meta["fallbacks"]), [float(t) for t in meta["earlier"]])
    return Checkpoint(meta["key"], int(meta["seed"]), state, values, history,
                      meta["seeding"], meta["coarse_start"], float(meta["elapsed_s"]))


def usable_checkpoint(path: str | Path, key: str, n_variables: int,
                      seed: int | None = None) -> tuple[Checkpoint | None, str]:
    """(the checkpoint at ``path`` if it is one of this problem, settings and ``seed``
    (``key``: checkpoint_key), why not)."""
    if not Path(path).is_file():
        return None, "none saved"
    try:
        ckpt = load_checkpoint(path)
    except (OSError, ValueError, KeyError) as exc:
        return None, f"unreadable ({exc})"
    if seed is not None and ckpt.seed != seed:
        return None, f"it is seed {ckpt.seed}'s, not seed {seed}'s"
    if ckpt.key != key:
        return None, "another problem or other solver settings"
    if len(ckpt.values) != n_variables:
        return None, f"{len(ckpt.values)} variables against the model's {n_variables}"
    if not ckpt.state.stages:
        return None, "no stage in it"
    return ckpt, ""
