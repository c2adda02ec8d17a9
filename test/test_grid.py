"""Experiment grids on a real Dask cluster: a ``dask scheduler`` and two ``dask worker``
processes on 127.0.0.1, started here as subprocesses and stopped here (process groups).

The grid of bench/benchmark_grid.py (monopod hop N = 14 with two seeds, final eps 1e-2; the biped
steady state at N = 24 and the 45 deg right turn from its apex) runs while one worker
process is SIGKILLed in the middle of a hop. Here the two biped plans stop after stage 0
(final eps 1000): the test is about the grid (the turn waits for the gait and starts from
its apex), and stage 0 alone costs 22 + 46 s against 166 + 171 s to eps 1e-2 (2026-12-17,
N = 24, seed 0). The grid still completes, every result is there once and passes the
verifier again (at its own eps), and both workers' names are on the results.
Run again with ``resume``, nothing is solved. Failed tasks (a time limit passed before the
first stage) are recorded with their reason, and the turn that needed the failed gait is too.
The SLURM path is the job script dask-jobqueue writes (there is no SLURM here).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's bench package

from bench.benchmark_grid import small_grid  # noqa: E402  (the grid the benchmark times)
from traj_gen.errors import InvalidRequest  # noqa: E402
from traj_gen.experiments.grid import run_grid  # noqa: E402
from traj_gen.experiments.presets import PRESET_DIR  # noqa: E402
from traj_gen.planning.keys import request_key  # noqa: E402

BIN = Path(sys.executable).parent
WORKERS = ("w0", "w1")
BIPED_EPS = 1000.0  # stage 0 only (module docstring)


def grid_under_test() -> list[Any]:
    """bench/benchmark_grid.py's small grid, the biped plans cut to stage 0."""
    exps = small_grid()
    for exp in exps:
        if exp.request.robot == "biped":
            exp.request = replace(exp.request, final_eps=BIPED_EPS)
    return exps


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start(cmd: list[str], log: Path) -> subprocess.Popen:
    # Own session: the process group takes the nanny's worker child along when stopped.
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
           "MKL_NUM_THREADS": "1"}
    return subprocess.Popen(cmd, stdout=log.open("w"), stderr=subprocess.STDOUT, env=env,
                            start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=5)
    except ProcessLookupError:
        return
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory) -> Iterator[dict[str, Any]]:
    """A scheduler and two 1-thread workers (each under its nanny, as `dask worker` runs)."""
    from distributed import Client

    logs = tmp_path_factory.mktemp("dask_logs")
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs = [_start([str(BIN / "dask"), "scheduler", "--host", "127.0.0.1", "--port",
                     address.rsplit(":", 1)[1], "--no-dashboard"], logs / "scheduler.log")]
    try:
        for name in WORKERS:
            procs.append(_start([str(BIN / "dask"), "worker", address, "--nthreads", "1",
                                 "--name", name, "--no-dashboard", "--death-timeout", "60"],
                                logs / f"{name}.log"))
        client = Client(address, timeout=60)
        client.wait_for_workers(len(WORKERS), timeout=60)
        try:
            yield {"address": address, "client": client, "logs": logs}
        finally:
            client.close(timeout=10)
    finally:
        for proc in reversed(procs):
            _stop(proc)


def _kill_mid_hop(address: str, killed: dict[str, Any], stop: threading.Event) -> None:
    """SIGKILL the worker process solving a monopod hop once it has been at it for 8 s
    (past the model build, into the ladder)."""
    from distributed import Client

    seen: dict[tuple[str, str], float] = {}
    with Client(address, timeout=30) as client:
        while not stop.is_set():
            # A lambda travels by value; a function of this module would need it importable
            # on the workers.
            executing = client.run(lambda dask_worker: [str(ts.key) for ts in
                                                        dask_worker.state.executing])
            for addr, keys in executing.items():
                for key in (k for k in keys if k.startswith("monopod_hop/seed-")):
                    first = seen.setdefault((addr, key), time.monotonic())
                    if time.monotonic() - first >= 8.0:
                        pid = client.run(os.getpid, workers=[addr])[addr]
                        os.kill(pid, signal.SIGKILL)
                        killed.update(address=addr, pid=pid, keys=[key])
                        return
            time.sleep(0.5)


@pytest.fixture(scope="module")
def killed_grid(cluster, tmp_path_factory) -> dict[str, Any]:
    out = tmp_path_factory.mktemp("grid")
    killed: dict[str, Any] = {}
    stop = threading.Event()
    killer = threading.Thread(target=_kill_mid_hop, args=(cluster["address"], killed, stop),
                              daemon=True)
    killer.start()
    t0 = time.monotonic()
    try:
        summary = run_grid(grid_under_test(), out, cluster["client"], library=out / "library",
                           progress=False, poll_s=0.25)
    finally:
        stop.set()
        killer.join(timeout=30)
    return {"out": out, "summary": summary, "killed": killed, "wall": time.monotonic() - t0}


def test_grid_survives_a_killed_worker_and_every_result_verifies(killed_grid, cluster):
    from traj_gen.model import load_robot
    from traj_gen.optimize.verify import verify_trajectory
    from traj_gen.trajectory import Trajectory

    out, summary, killed = killed_grid["out"], killed_grid["summary"], killed_grid["killed"]
    assert killed.get("pid"), "no worker was killed mid-hop: the test proved nothing"
    assert any(k.startswith("monopod_hop/seed-") for k in killed["keys"])
    assert summary["tasks"] == 4 and summary["failed"] == 0
    expected = {"monopod_hop": [0, 1], "biped_steady_2ms": [0], "biped_turn_right45_2ms": [0]}
    names, addresses = set(), {}
    robots: dict[str, Any] = {}
    for exp, seeds in expected.items():
        index = json.loads((out / exp / "results.json").read_text())
        assert [r["seed"] for r in index["seeds"]] == seeds  # each task once
        assert sorted(p.name for p in (out / exp).iterdir()) == sorted(
            ["results.json", *(f"seed_{s}.npz" for s in seeds)])  # nothing partial beside
        for rec in index["seeds"]:
            assert rec["success"], rec.get("message")
            on = rec["solved_on"]
            assert on["threads"]["OMP_NUM_THREADS"] == "1"
            assert on["versions"]["distributed"] and on["host"] and on["traj_gen_commit"]
            names.add(on["worker_name"])
            addresses[(exp, rec["seed"])] = on["worker"]
            traj = Trajectory.load(out / exp / rec["file"])
            assert traj.request["solved_on"]["worker"] == on["worker"]
            robot = robots.setdefault(traj.robot, load_robot(traj.robot))
            report = verify_trajectory(traj, robot, friction=traj.request["friction"],
                                       mu=traj.request["mu"], eps=traj.request["final_eps"],
                                       horizon=traj.request["horizon"])
            assert report["passed"], report.get("failed")
    assert names == set(WORKERS)
    # The hop the killed process held was solved again, by a live one.
    (hop_key,) = [k for k in killed["keys"] if k.startswith("monopod_hop/seed-")]
    seed = int(hop_key.split("seed-")[1].split("-")[0])
    assert addresses[("monopod_hop", seed)] != killed["address"]
    # The turn started from the grid's own steady state: solved once, as the experiment.
    steady = Trajectory.load(out / "biped_steady_2ms" / "seed_0.npz")
    turn = Trajectory.load(out / "biped_turn_right45_2ms" / "seed_0.npz")
    apex = turn.request["extras"]["apex"]
    assert apex["source"] == f"steady-state:{request_key(grid_under_test()[1].request)}"
    assert apex["q"] == pytest.approx(list(steady.q[0]))
    assert not (out / "prerequisites").exists()
    library = json.loads((out / "library" / "index.json").read_text())
    assert len(library) == 4


def test_resume_solves_nothing_already_done(killed_grid, cluster):
    out = killed_grid["out"]
    before = {p: p.stat().st_mtime_ns for p in out.glob("*/seed_*.npz")}
    t0 = time.monotonic()
    summary = run_grid(grid_under_test(), out, cluster["client"], resume=True, progress=False)
    assert summary["tasks"] == 0 and time.monotonic() - t0 < 60
    for exp, index in summary["experiments"].items():
        assert all(r.get("resumed") and r["success"] for r in index["seeds"]), exp
        assert index["success_count"] == len(index["seeds"])
    assert {p: p.stat().st_mtime_ns for p in out.glob("*/seed_*.npz")} == before


def test_a_resume_of_fewer_seeds_keeps_the_others_in_the_index(killed_grid, cluster,
                                                               tmp_path):
    # The grid run again for each experiment's last seed alone: nothing is solved, and
    # every seed the first run solved stays in its results.json.
    out = tmp_path / "grid"
    shutil.copytree(killed_grid["out"], out)
    exps = grid_under_test()
    for exp in exps:
        exp.request = replace(exp.request, seeds=exp.request.seeds[-1:])
    summary = run_grid(exps, out, cluster["client"], resume=True, progress=False)
    assert summary["tasks"] == 0
    for name, first in killed_grid["summary"]["experiments"].items():
        kept = json.loads((out / name / "results.json").read_text())
        assert [r["seed"] for r in kept["seeds"]] == [r["seed"] for r in first["seeds"]], name
        assert kept["optimum_seed"] == first["optimum_seed"], name


def test_failed_tasks_are_recorded_with_their_reason(cluster, tmp_path):
    # A time limit the ladder has passed before its first stage: the gait fails at once, and
    # the turn that needs its apex must be recorded failed too, not wait for it.
    _hop, steady, turn = small_grid()
    steady.request = replace(steady.request, time_limit=1e-3)
    turn.request = replace(turn.request, time_limit=1e-3)
    summary = run_grid([steady, turn], tmp_path, cluster["client"], progress=False)
    assert summary["tasks"] == 2 and summary["failed"] == 2
    s_rec = summary["experiments"]["biped_steady_2ms"]["seeds"][0]
    t_rec = summary["experiments"]["biped_turn_right45_2ms"]["seeds"][0]
    assert not s_rec["success"] and "no seed succeeded" in s_rec["message"]
    assert not t_rec["success"] and t_rec["message"].startswith("prerequisite steady-state:")
    on_disk = json.loads((tmp_path / "biped_turn_right45_2ms" / "results.json").read_text())
    assert on_disk["success_count"] == 0 and on_disk["optimum_file"] is None


def test_duplicate_experiment_names_are_refused(cluster, tmp_path):
    hop = small_grid()[0]
    with pytest.raises(InvalidRequest) as exc:
        run_grid([hop, hop], tmp_path, cluster["client"], progress=False)
    assert exc.value.field == "preset" and "monopod_hop" in str(exc.value)
    # A bad field is named before anything reaches the workers.
    hop.request = replace(hop.request, friction="ice")
    with pytest.raises(InvalidRequest) as exc:
        run_grid([hop], tmp_path, cluster["client"], progress=False)
    assert exc.value.field == "friction" and not list(tmp_path.iterdir())


# ----- the SLURM path: the job script dask-jobqueue would submit (no SLURM here) ---------

def test_slurm_job_script_runs_single_thread_workers(tmp_path, capsys):
    from traj_gen.experiments.cli import main

    cfg = tmp_path / "grid.yaml"
    cfg.write_text("slurm:\n  queue: short\n  account: lab42\n  cores: 8\n  memory: 16GB\n"
                   "  walltime: '02:00:00'\n  job_extra_directives: ['--constraint=intel']\n"
                   f"  log_directory: {tmp_path / 'logs'}\n")
    assert main(["run", "biped_steady_2ms", "--cluster", "slurm", "--job-script",
                 "--grid-config", str(cfg)]) == 0
    script = capsys.readouterr().out
    for line in ("#SBATCH -p short", "#SBATCH -A lab42", "#SBATCH --cpus-per-task=8",
                 "#SBATCH --mem=15G", "#SBATCH -t 02:00:00", "#SBATCH --constraint=intel",
                 "export OMP_NUM_THREADS=1", "export OPENBLAS_NUM_THREADS=1"):
        assert line in script.splitlines(), line
    worker = [ln for ln in script.splitlines() if "distributed.cli.dask_worker" in ln]
    assert len(worker) == 1 and worker[0].startswith(sys.executable)
    assert "--nthreads 1" in worker[0] and "--nworkers 8" in worker[0]
    assert "--nanny" in worker[0]  # a killed worker process is restarted inside its job


def test_grid_config_names_the_bad_key(tmp_path):
    from traj_gen.experiments.cluster import load_config, open_client

    cfg = tmp_path / "grid.yaml"
    cfg.write_text("slurm:\n  partition: short\n")
    with pytest.raises(InvalidRequest) as exc:
        load_config(cfg)
    assert exc.value.field == "slurm.partition" and "queue" in str(exc.value)
    cfg.write_text("pbs: {}\n")
    with pytest.raises(InvalidRequest) as exc:
        load_config(cfg)
    assert exc.value.field == "pbs" and "slurm" in str(exc.value)
    with pytest.raises(InvalidRequest) as exc, open_client(cluster="slurm", jobs=0):
        pass
    assert exc.value.field == "jobs"
    with pytest.raises(InvalidRequest) as exc, open_client(scheduler="10.0.0.5:8786"):
        pass
    assert exc.value.field == "scheduler" and "tcp://" in str(exc.value)


def test_local_cluster_workers_run_blas_single_threaded(monkeypatch):
    from traj_gen.experiments.cluster import local_client
    from traj_gen.experiments.grid import where_solved

    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        monkeypatch.delenv(name, raising=False)  # the cluster must set them, not inherit them

    with local_client(1, dashboard_address=":0") as (client, label):
        on = client.submit(where_solved, pure=False).result(timeout=60)
        assert label.startswith("LocalCluster, 1 worker")
    assert on["worker"].startswith("tcp://127.0.0.1:") and on["pid"] != os.getpid()
    assert on["threads"] == {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                             "MKL_NUM_THREADS": "1"}


def test_cli_sends_presets_to_a_scheduler(cluster, tmp_path):
    from traj_gen.experiments.cli import main

    # Crude hops (N = 12, the ladder stopped at eps 100): the command's plumbing, in seconds.
    code = main(["run", "monopod_hop", "--seeds", "3", "--nodes", "12", "--final-eps", "100",
                 "--scheduler", cluster["address"], "--out", str(tmp_path), "--no-progress"])
    index = json.loads((tmp_path / "monopod_hop" / "results.json").read_text())
    assert code == 0 and index["scheduler"] == "dask"
    assert 1 <= index["workers"] <= len(WORKERS)  # the cluster's count, not a placeholder
    (rec,) = index["seeds"]
    assert rec["seed"] == 3 and rec["success"] and rec["stages"][-1]["eps"] == 100.0
    assert rec["solved_on"]["worker_name"] in WORKERS
    assert (tmp_path / "monopod_hop" / "seed_3.npz").is_file()
    assert json.loads((tmp_path / "grid.json").read_text())["tasks"] == 1


def test_bench_projection_schedules_dependents_after_their_gait(tmp_path):
    from bench import benchmark_grid as bench_grid

    steady = [{"name": f"s{i}", "s": 10.0, "group": "g", "after": ""} for i in range(2)]
    turns = [{"name": f"t{i}", "s": 20.0, "group": "", "after": "g"} for i in range(2)]
    hops = [{"name": f"h{i}", "s": 5.0, "group": "", "after": ""} for i in range(4)]
    plans = steady + turns + hops
    assert bench_grid.makespan(plans, 1) == 80.0  # one worker: the sum
    # Two workers: the gait's seeds first (10 s), then both turns (20 s), hops fill in after.
    assert bench_grid.makespan(plans, 2) == 40.0
    assert bench_grid.makespan(plans, 64) == 30.0  # the critical path: gait, then a turn
    times = tmp_path / "times.json"
    times.write_text(json.dumps({"steady-state": 100.0, "turn": 200.0, "monopod-hop": 5.0}))
    proj = bench_grid.projection([times], [1, 64])
    # every biped preset's 5 seeds (the thesis's 24 experiments and our variants) + the monopod
    assert proj["plans"] == 5 * len(list(PRESET_DIR.glob("biped_*.yaml"))) \
        + bench_grid.MONOPOD_STUDY >= 24 * 5 + bench_grid.MONOPOD_STUDY
    assert proj["makespan_h"]["1"] == pytest.approx(proj["plan_hours"])
    assert proj["critical_path_h"] <= proj["makespan_h"]["64"] < proj["makespan_h"]["1"] / 10
    assert any("acceleration" in n for n in proj["notes"])  # a stand-in time is said
