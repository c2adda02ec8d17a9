"""The clusters ``traj-gen run`` sends its grid to: embedded, any Dask scheduler, or SLURM.

    with open_client() as (client, label):                       # LocalCluster, 1 worker a core
    with open_client(scheduler="tcp://10.0.0.5:8786") as ...     # any running Dask cluster
    with open_client(cluster="slurm", jobs=4) as ...             # dask-jobqueue on SLURM

Every worker runs one task at a time on one thread: an Ipopt solve is single-threaded work
whose BLAS, left to itself, spins threads on every core (conftest.py's finding), so
``OMP_NUM_THREADS`` and friends are 1 inside the workers (the LocalCluster's nannies set them
before the worker starts; the SLURM job script exports them). Settings: config/grid.yaml.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from traj_gen.errors import InvalidRequest
from traj_gen.planning.solver_process import SINGLE_THREAD_ENV, cores

CONFIG = Path(__file__).resolve().parents[2] / "config" / "grid.yaml"
CLUSTERS = ("local", "slurm")
LOCAL_KEYS = ("workers", "dashboard_address")
SLURM_KEYS = ("queue", "account", "cores", "memory", "walltime", "job_extra_directives",
              "python", "local_directory", "log_directory", "interface")


def load_config(path: str | Path | None = None) -> dict[str, dict[str, Any]]:
    """config/grid.yaml (or ``path``); InvalidRequest names an unknown section or key."""
    path = Path(path) if path is not None else CONFIG
    if not path.is_file():
        raise InvalidRequest("grid_config", f"no such file: {path}")
    data = yaml.safe_load(path.read_text()) or {}
    allowed = {"local": LOCAL_KEYS, "slurm": SLURM_KEYS}
    if not isinstance(data, dict):
        raise InvalidRequest("grid_config", f"{path}: the top level must be a mapping")
    for section, body in data.items():
        if section not in allowed:
            raise InvalidRequest(str(section), f"unknown section of {path.name}; allowed: "
                                 f"{list(allowed)}")
        bad = sorted(set(body or {}) - set(allowed[section]))
        if bad:
            raise InvalidRequest(f"{section}.{bad[0]}", f"unknown key in {path.name}; "
                                 f"allowed: {list(allowed[section])}")
    return {k: dict(data.get(k) or {}) for k in allowed}


@contextlib.contextmanager
def local_client(workers: int | None = None, dashboard_address: str = ":8787"
                 ) -> Iterator[tuple[Any, str]]:
    """An embedded LocalCluster: ``workers`` processes (default one per core) of one thread."""
    from distributed import Client, LocalCluster

    n = workers or cores()
    if n < 1:
        raise InvalidRequest("workers", f"must be at least 1, got {n}")
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                      dashboard_address=dashboard_address, env=dict(SINGLE_THREAD_ENV)
                      ) as cluster, Client(cluster) as client:
        yield client, f"LocalCluster, {n} worker(s) x 1 thread"


def slurm_cluster(settings: dict[str, Any]) -> Any:
    """A dask-jobqueue SLURMCluster from config/grid.yaml's ``slurm`` section (no job is
    submitted until it is scaled). Each job runs ``cores`` single-thread worker processes."""
    from dask_jobqueue import SLURMCluster

    bad = sorted(set(settings) - set(SLURM_KEYS))
    if bad:
        raise InvalidRequest(f"slurm.{bad[0]}", f"allowed: {list(SLURM_KEYS)}")
    n = int(settings.get("cores") or 1)
    if n < 1:
        raise InvalidRequest("slurm.cores", f"must be at least 1, got {n}")
    prologue = [f"export {k}={v}" for k, v in SINGLE_THREAD_ENV.items()]
    kwargs = {k: settings[k] for k in ("queue", "account", "walltime", "local_directory",
                                       "log_directory", "interface") if settings.get(k)}
    return SLURMCluster(cores=n, processes=n, memory=str(settings.get("memory") or "4GB"),
                        job_extra_directives=list(settings.get("job_extra_directives") or []),
                        job_script_prologue=prologue,
                        python=settings.get("python") or sys.executable, **kwargs)


@contextlib.contextmanager
def open_client(scheduler: str | None = None, cluster: str = "local", jobs: int | None = None,
                workers: int | None = None, config: str | Path | None = None
                ) -> Iterator[tuple[Any, str]]:
    """A Dask client and a label for logs: the scheduler at ``scheduler``, else a cluster of
    kind ``cluster`` (``local``: embedded; ``slurm``: ``jobs`` SLURM jobs)."""
    if cluster not in CLUSTERS:
        raise InvalidRequest("cluster", f"{cluster!r}; allowed: {list(CLUSTERS)}")
    if scheduler and cluster != "local":
        raise InvalidRequest("scheduler", "give either --scheduler or --cluster slurm, not both")
    settings = load_config(config)
    from distributed import Client

    if scheduler:
        if not scheduler.startswith(("tcp://", "tls://", "ucx://", "inproc://")):
            raise InvalidRequest("scheduler", f"{scheduler!r}: expected an address like "
                                 "tcp://HOST:8786")
        with Client(scheduler) as client:
            n = len(client.scheduler_info().get("workers", {}))
            yield client, f"scheduler {scheduler} ({n} worker(s) now)"
        return
    if cluster == "slurm":
        if not jobs or jobs < 1:
            raise InvalidRequest("jobs", f"--cluster slurm needs --jobs K >= 1, got {jobs}")
        with slurm_cluster(settings["slurm"]) as sc, Client(sc) as client:
            sc.scale(jobs=jobs)
            yield client, f"SLURM, {jobs} job(s) x {settings['slurm'].get('cores', 1)} worker(s)"
        return
    local = settings["local"]
    with local_client(workers or local.get("workers"),
                      str(local.get("dashboard_address") or ":8787")) as pair:
        yield pair
