"""The planner's FIFO queue on its own (plain threads, no ROS): order, capacity, withdraw, stop."""

from __future__ import annotations

import threading
import time

import pytest

from traj_gen.ros.solve_queue import Job, QueueFull, SolveQueue


def _until(check, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not check() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert check(), "timed out"


def test_jobs_run_one_at_a_time_in_order_and_the_line_is_bounded():
    changes: list[int] = []
    queue = SolveQueue(max_queue=2, on_change=lambda: changes.append(1))
    gate = threading.Event()
    ran: list[str] = []
    running = threading.Lock()

    def work(name: str):
        def run() -> str:
            assert running.acquire(blocking=False), "two jobs at once"
            try:
                gate.wait(5.0)
                ran.append(name)
                return f"{name} done"
            finally:
                running.release()
        return run

    jobs = [Job(work=work(n), label=n) for n in "abc"]
    for job in jobs:  # at once: the worker may not even have taken the first yet
        queue.submit(job)
    with pytest.raises(QueueFull, match=r"max_queue = 2"):
        queue.submit(Job(work=work("d")))
    _until(lambda: queue.position(jobs[0]) == 0)
    assert [queue.position(j) for j in jobs] == [0, 1, 2] and len(queue) == 3
    late = Job(work=work("x"))
    gate.set()
    _until(lambda: all(j.finished for j in jobs))
    assert ran == ["a", "b", "c"] and [j.outcome for j in jobs] == ["a done", "b done", "c done"]
    assert all(j.started is not None and j.waited >= 0 for j in jobs)
    assert jobs[0].started <= jobs[1].started <= jobs[2].started
    assert queue.position(jobs[0]) is None and changes
    queue.submit(late)  # room again
    _until(lambda: late.finished)
    queue.stop("stopped")


def test_withdraw_takes_a_waiting_job_out_and_stop_finishes_the_rest():
    queue = SolveQueue(max_queue=3)
    gate = threading.Event()
    first = Job(work=lambda: gate.wait(5.0) and "first")
    second, third = Job(work=lambda: "second"), Job(work=lambda: "third")
    for job in (first, second, third):
        queue.submit(job)
    _until(lambda: queue.position(first) == 0)
    assert not queue.withdraw(first, "canceled")  # running: it stops by its own should_stop
    assert queue.withdraw(second, "canceled") and second.outcome == "canceled"
    assert queue.position(third) == 1 and queue.waiting() == 1
    queue.stop("shutting down", timeout=0.1)
    assert third.finished and third.outcome == "shutting down"
    with pytest.raises(RuntimeError, match="stopped"):
        queue.submit(Job(work=lambda: None))
    gate.set()
    _until(lambda: first.finished)
    assert first.outcome == "first"


def test_max_queue_zero_runs_one_and_refuses_the_next():
    queue = SolveQueue(max_queue=0)
    gate = threading.Event()
    queue.submit(Job(work=lambda: gate.wait(5.0)))
    with pytest.raises(QueueFull):
        queue.submit(Job(work=lambda: None))
    gate.set()
    queue.stop(None)
    with pytest.raises(ValueError, match="max_queue"):
        SolveQueue(max_queue=-1)
