"""On-disk cache of derived robot models, keyed by what the derivation reads.

Key = sha256(DERIVATION_VERSION + signature), the signature being
derivation.dynamics_signature(description): the masses, lengths, radii, offsets, gravity and
names, not the bounds, joint limits, motor or comments (they do not enter the equations of
motion). Editing a dynamic parameter or the derivation code gives a new key, so a stale model
is never loaded; editing a limit reuses the derived model. Entries are pickles written to a
temporary file in the cache directory and renamed into place, so a concurrent reader never
sees half a file.
The symbolic part is kept as nested pickle bytes and only unpickled when asked for, which
keeps a cached load to the generated source code (milliseconds).
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

from traj_gen.model.derivation import DERIVATION_VERSION

ENV_VAR = "TRAJ_GEN_CACHE"


def cache_dir() -> Path:
    """$TRAJ_GEN_CACHE, else ~/.cache/traj_gen (read at each call, so tests can redirect)."""
    env = os.environ.get(ENV_VAR)
    return Path(env) if env else Path.home() / ".cache" / "traj_gen"


def cache_key(signature: str) -> str:
    """sha256 of the derivation version and ``signature`` (derivation.dynamics_signature)."""
    h = hashlib.sha256()
    h.update(DERIVATION_VERSION.encode())
    h.update(b"\0")
    h.update(signature.encode())
    return h.hexdigest()


def cache_path(robot_name: str, signature: str) -> Path:
    safe = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in robot_name) or "robot"
    return cache_dir() / f"{safe}-{cache_key(signature)[:24]}.pkl"


def load_entry(path: Path, signature: str) -> dict[str, Any] | None:
    """The cached entry, or None if absent, unreadable or for another key/version."""
    try:
        with open(path, "rb") as fh:
            entry = pickle.load(fh)
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
        return None
    if not isinstance(entry, dict) or entry.get("key") != cache_key(signature):
        return None
    return entry


def store_entry(path: Path, entry: dict[str, Any]) -> None:
    """Atomic write (temp file + rename). A read-only cache dir only costs re-derivation."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(entry, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        try:
            os.unlink(tmp)
        except OSError:
            pass
