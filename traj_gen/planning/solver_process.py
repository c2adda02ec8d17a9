"""One seed's ``plan`` in a child process, so that the caller can end it at any moment.

Inside the solver, a time limit and a stop are looked at only between Ipopt iterations, and
one iteration (one MUMPS factorization) of the biped at N = 100 took 200-630 s. A child
process can be ended at once (SIGTERM, then SIGKILL), and a crash in it (a segfault in the
solver, the OOM killer's SIGKILL) ends only the child: the caller gets a SolveFailed that
says how the solver process died, and goes on serving.

The child is forked from multiprocessing's fork server (never from the caller itself: the ROS
node has threads, and a forked copy of their locks can hang). The server is a fresh process
that has imported the solver's modules once (PRELOAD), so a child starts without a new
interpreter or its imports, and with one BLAS thread (SINGLE_THREAD_ENV). A child that
answered is kept, idle, for the next solve (up to one a core): it keeps the problems it
built (planning/built_problems.py), so a request of the same layout, another seed or mu,
starts solving without a build. A child that was ended, died or raised is never used
again. It sends back
over a pipe every finished stage, every heartbeat (one a second when the caller wants none:
where the solve is), and at the end its outcome: the Trajectory, or what plan raised. A
solve through steps towards a far request sends each step's trajectory as it is solved, for
the caller to record. The stage checkpoint is written by the child after every solved
stage, so a stopped or killed child loses at most the stage it was in.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import threading
import time
import traceback
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed
from traj_gen.planning.built_problems import layout_key
from traj_gen.request import PlanRequest

# SIGTERM ends the child at once (it has no handler for it, MUMPS or not); SIGKILL after
# this grace only if it did not.
TERM_GRACE_S = 0.5
_PARENT_CHECK_S = 0.5  # how often a child looks whether its parent is still there
BEAT_EVERY_S = 1.0  # heartbeats sent at most this often when the caller asked for none

_running: dict[int, int] = {}  # pid -> seed of this process's live solver children
_idle: list[_Worker] = []  # children that answered, waiting for the next solve
_lock = threading.Lock()

# A solve is single-threaded work and the planner runs one solver process a core, but the
# BLAS under MUMPS, left to itself, spins a thread on every core. 2026-12-24, monopod hop
# N = 50 from its neighbour, 411 iterations, one process: 26.6 s user + 24.5 s system for
# 24-27 s wall; with one thread 21.3 + 4.1 s. A setting the caller made is kept.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "MKL_NUM_THREADS": "1"}
# Imported once by the fork server, not by every child (a module that cannot be imported is
# skipped there). See bench/findings.md, 2026-12-24 "solver processes from a fork server".
PRELOAD = ("traj_gen.planning.planner", "traj_gen.model.robot",
           "traj_gen.optimize.backends.casadi_backend")


def use_one_blas_thread() -> None:
    """SINGLE_THREAD_ENV into this process's environment, where it has no setting of its own:
    for the solver processes it starts, and for its own solves if the solver's libraries are
    not loaded yet (they read the settings once, when they are loaded)."""
    for name, value in SINGLE_THREAD_ENV.items():
        os.environ.setdefault(name, value)


def _context() -> Any:
    """The fork server's context. The server is started by the first child and inherits this
    process's environment then, which the thread settings are put into first."""
    use_one_blas_thread()
    if "forkserver" not in mp.get_all_start_methods():  # Windows: a new interpreter a child
        return mp.get_context("spawn")
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(list(PRELOAD))
    return ctx


def cores() -> int:
    """Cores this process may use (the affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def running_solvers() -> dict[int, int]:
    """pid -> seed of the solver children this process is running now (to watch or end
    one from outside, e.g. a test that stands in for the OOM killer)."""
    with _lock:
        return dict(_running)


def idle_solvers() -> list[int]:
    """pids of the solver children kept for the next solve."""
    with _lock:
        return [w.pid for w in _idle]


def close_idle_solvers() -> None:
    """End the kept children (and free the problems they hold)."""
    with _lock:
        workers = list(_idle)
        _idle.clear()
    for w in workers:
        w.close()


class _Worker:
    """A solver process that solves one job after another, sent over its pipe."""

    def __init__(self) -> None:
        with _lock:
            ctx = _context()
        self.conn, child_end = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_worker_main, name="traj_gen solver", daemon=True,
                                   args=(child_end,))
        self.process.start()
        child_end.close()  # the parent's copy: EOF on ours once the child is gone
        self.pid = self.process.pid
        self.layouts: set[str] = set()  # the layouts it built, where the next job fits best

    def close(self) -> None:
        self.conn.close()  # the child reads EOF and exits
        self.process.join(TERM_GRACE_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(1.0)


def _take_worker(layout: str) -> _Worker:
    """An idle child, one that built ``layout`` before if there is one, else a new one."""
    with _lock:
        live = [w for w in _idle if w.process.is_alive()]
        gone = [w for w in _idle if w not in live]
        _idle[:] = live
        fits = [w for w in live if layout in w.layouts]
        worker = (fits or live or [None])[-1]
        if worker is not None:
            _idle.remove(worker)
    for w in gone:
        w.close()
    return worker if worker is not None else _Worker()


def _give_back(worker: _Worker) -> None:
    with _lock:
        if worker.process.is_alive() and len(_idle) < cores():
            _idle.append(worker)
            return
    worker.close()


@dataclass
class Outcome:
    """How one child ended: ``kind`` "trajectory", "failed", "cancelled", "invalid", "error"
    (plan raised something unexpected) or "died" (no answer: killed or crashed)."""

    kind: str
    value: Any = None  # the Trajectory; the SolveFailed's (message, attempts, timings, size)
    message: str = ""


class SolverChild:
    """``plan`` of a one-seed request in a child process (started at once)."""

    def __init__(self, request: PlanRequest, options: dict[str, Any] | None = None, *,
                 checkpoint: str | Path | None = None, deadline: float | None = None,
                 heartbeats: bool = False, keep: bool = True) -> None:
        """``options``: plan's other keyword arguments (settings, gait, ...), picklable.
        ``keep``: once it answered, the process waits for the next solve (else it ends)."""
        self.keep = keep
        self.seed = request.seeds[0]
        layout = layout_key(request)
        job = (request, dict(options or {}), checkpoint, deadline, heartbeats)
        self._worker = _take_worker(layout)
        try:
            self._worker.conn.send(job)
        except (OSError, ValueError):  # a kept process that died while idle: a new one
            self._worker.close()
            self._worker = _Worker()
            self._worker.conn.send(job)
        self._worker.layouts.add(layout)
        self._conn, self.process, self.pid = \
            self._worker.conn, self._worker.process, self._worker.pid
        with _lock:
            _running[self.pid] = self.seed
        self.outcome: Outcome | None = None

    @property
    def waitables(self) -> list[Any]:
        return [self._conn, self.process.sentinel]

    def messages(self) -> list[tuple[str, Any]]:
        """What the child sent since the last call ("stage", StageStats) / ("beat",
        Heartbeat) / ("step", (PlanRequest, Trajectory)), without blocking; sets ``outcome``
        once the child is done."""
        got: list[tuple[str, Any]] = []
        while self.outcome is None:
            try:
                if not self._conn.poll():
                    if not self.process.is_alive():
                        self._conn_drained_or_died()
                    break
                kind, value = self._conn.recv()
            except (EOFError, OSError):
                self._died()
                break
            except Exception as exc:  # a message cut off by the child's death
                self._died(f"; its last message was unreadable ({exc})")
                break
            if kind in ("stage", "beat", "step"):
                got.append((kind, value))
            else:
                self.outcome = Outcome(kind, value)
                self._release(reuse=kind != "error")
        return got

    def _conn_drained_or_died(self) -> None:
        # The child exited; whatever it sent before is still in the pipe.
        if self._conn.poll(0.05):
            return
        self._died()

    def _died(self, extra: str = "") -> None:
        self.process.join(1.0)
        self.outcome = Outcome("died", message=death_message(self.process.exitcode) + extra)
        self._release(reuse=False)

    def stop(self) -> None:
        """End the child now (SIGTERM, SIGKILL after TERM_GRACE_S) unless it is done."""
        stop_all([self])

    def _release(self, reuse: bool) -> None:
        with _lock:
            _running.pop(self.pid, None)
        if reuse and self.keep:
            _give_back(self._worker)
        else:
            self._worker.close()


def stop_all(children: list[SolverChild]) -> None:
    """End every still running child: all are sent SIGTERM first, so they share the grace.
    One that answered already is left alone (it may be solving for another caller now)."""
    children = [c for c in children if c.outcome is None]
    live = [c for c in children if c.process.is_alive()]
    for c in live:
        c.process.terminate()
    end = time.monotonic() + TERM_GRACE_S
    for c in live:
        c.process.join(max(end - time.monotonic(), 0.0))
    for c in live:
        if c.process.is_alive():
            c.process.kill()
            c.process.join(1.0)
    for c in children:
        c.outcome = Outcome("stopped")
        with _lock:
            _running.pop(c.pid, None)
        if not c._conn.closed:
            c._conn.close()


def death_message(exitcode: int | None) -> str:
    """The solver process's end, in words, for a SolveFailed."""
    if exitcode is None:
        return "the solver process did not answer and did not end"
    if exitcode < 0:
        number = -exitcode
        try:
            name = signal.Signals(number).name
        except ValueError:
            name = "unknown signal"
        why = {signal.SIGKILL: "; the kernel's OOM killer sends it when memory runs out",
               signal.SIGSEGV: "; the solver crashed"}.get(number, "")
        return f"the solver process died: killed by signal {number} ({name}{why})"
    return f"the solver process died: it exited with code {exitcode} without an answer"


# ----- the child -------------------------------------------------------------------------------

def _worker_main(conn: Connection) -> None:
    # Ctrl-C in a terminal reaches the whole process group: the parent decides, and ends us.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):  # the caller let us go, or is gone
            return
        if not _solve_job(conn, *job):
            return  # plan raised something unexpected: this process is not trusted again


def _solve_job(conn: Connection, request: PlanRequest, options: dict[str, Any],
               checkpoint: str | Path | None, deadline: float | None,
               heartbeats: bool) -> bool:
    """Solve one job, sending what happens; False when plan raised an unexpected error."""
    from traj_gen.planning.planner import plan

    if deadline is not None:  # monotonic time is the machine's, the same in every process
        request = replace(request, time_limit=max(deadline - time.monotonic(), 1e-9))
    send = _Sender(conn)
    report = _Reporter(send, heartbeats)
    try:
        traj = plan(request, progress=report.stage, heartbeat=report.beat,
                    checkpoint=checkpoint, on_step=report.step, **options)
        report.flush()
        send("trajectory", traj)
    except SolveFailed as exc:
        report.flush()
        send("failed", (str(exc), exc.attempts, exc.timings, exc.problem_size))
    except Cancelled as exc:
        send("cancelled", str(exc))
    except InvalidRequest as exc:
        send("invalid", (exc.field, str(exc)))
    except BaseException as exc:  # the parent raises it, with this traceback
        send("error", f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}")
        return False
    return True


class _Reporter:
    """A finished stage is sent once its checkpoint is written: at the next stage's first
    iteration (or the next stage, or the end). The ladder reports a stage before it saves
    it, and a caller that stops the solve on a stage's report ends this process at once: it
    would lose the stage it was told of."""

    def __init__(self, send: _Sender, heartbeats: bool) -> None:
        self.send, self.heartbeats = send, heartbeats
        self.held: Any = None
        self.last_beat = (-1, 0.0)  # (stage, monotonic s) of the last heartbeat sent

    def stage(self, stage: Any) -> None:
        self.flush()
        self.held = stage

    def beat(self, beat: Any) -> None:
        self.flush()
        # Without a caller's heartbeat, one a second still tells the parent where the solve
        # is (a stop or a time limit then names the stage).
        now = time.monotonic()
        if self.heartbeats or beat.stage != self.last_beat[0] \
                or now - self.last_beat[1] >= BEAT_EVERY_S:
            self.last_beat = (beat.stage, now)
            self.send("beat", beat)

    def step(self, step: PlanRequest, solved: Any) -> None:
        self.flush()
        self.send("step", (step, solved))

    def flush(self) -> None:
        if self.held is not None:
            held, self.held = self.held, None
            self.send("stage", held)


class _Sender:
    """conn.send from the solving thread and, for heartbeats, nothing else at the same time."""

    def __init__(self, conn: Connection) -> None:
        self.conn, self.lock = conn, threading.Lock()

    def __call__(self, kind: str, value: Any) -> None:
        with self.lock:
            self.conn.send((kind, value))


def _exit_with_parent(parent: int) -> None:
    # A caller killed outright (SIGKILL) cannot end its children: they end themselves. Our
    # parent is the fork server, which exits as soon as the caller is gone.
    while os.getppid() == parent:
        time.sleep(_PARENT_CHECK_S)
    os._exit(1)
