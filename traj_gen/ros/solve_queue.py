"""First come, first served: the planner's requests wait in one FIFO queue, one solve at a time.

A solve takes the machine's cores for seconds to hours, so two solves at once would only make
both slower (and their stage timings meaningless); the queue makes the second client wait its
turn instead of refusing it. One worker thread takes the jobs in order and runs them; the
ROS callbacks that submitted them wait without holding an executor thread (see
planner_node), so any number of clients can wait while cancel requests and new goals are
still served.

This module is plain threading: no rclpy, so the rules below are testable on their own.
  - ``max_queue`` jobs may wait besides the running one; ``submit`` refuses the next one;
  - ``position(job)``: 0 while it runs, n >= 1 while it waits (1 = next), None when gone;
  - ``withdraw(job)`` takes a waiting job out (a canceled goal, a service whose time limit
    ran out while it waited); a running job is stopped by its own ``should_stop`` instead;
  - every change of the line (a job taken, finished or withdrawn) calls ``on_change``, so
    the waiting callbacks wake up and report their new position.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

TICK = 0.25  # s: how often waiting callbacks look at their time limit at the latest


class NextWakeup:
    """Awaiting this gives the executor thread back; the coroutine goes on at the executor's
    next wake-up (rclpy re-runs unfinished tasks each time it wakes: on any ROS event, the
    queue's guard condition or the node's tick timer). Plain Python: no rclpy needed."""

    def __await__(self) -> Any:
        yield


@dataclass(eq=False)
class Job:
    """One request in the line. ``work`` runs it in the worker thread and returns its outcome;
    ``outcome`` is set (then ``finished``) when it ran, or was withdrawn or stopped."""

    work: Callable[[], Any]
    label: str = ""
    submitted: float = field(default_factory=time.monotonic)  # monotonic s
    started: float | None = None  # monotonic s, when the worker took it
    outcome: Any = None
    finished: bool = False

    @property
    def waited(self) -> float:
        """Seconds spent waiting for its turn (so far, if still waiting)."""
        end = self.started if self.started is not None else time.monotonic()
        return end - self.submitted


class QueueFull(RuntimeError):
    """submit() when ``max_queue`` jobs are already waiting."""


class SolveQueue:
    def __init__(self, max_queue: int, on_change: Callable[[], None] = lambda: None,
                 name: str = "solve-queue") -> None:
        if max_queue < 0:
            raise ValueError(f"max_queue must be >= 0 (waiting requests), got {max_queue}")
        self.max_queue = max_queue
        self._on_change = on_change
        self._cv = threading.Condition()
        self._waiting: deque[Job] = deque()
        self._running: Job | None = None
        self._stopped = False
        self._worker = threading.Thread(target=self._loop, name=name, daemon=True)
        self._worker.start()

    # ----- the clients' side -----

    def submit(self, job: Job) -> int:
        """Put ``job`` at the end of the line; its position (0 = runs at once). QueueFull when
        ``max_queue`` jobs already wait, RuntimeError after ``stop``."""
        with self._cv:
            if self._stopped:
                raise RuntimeError("the queue is stopped (the node is shutting down)")
            # Counted with the running job, so a job submitted but not yet taken by the worker
            # does not open an extra place.
            if len(self._waiting) + (self._running is not None) > self.max_queue:
                raise QueueFull(
                    f"queue full: {len(self._waiting)} request(s) already wait behind the "
                    f"running one (max_queue = {self.max_queue}); try again when one finishes")
            self._waiting.append(job)
            self._cv.notify_all()
            position = self._position(job)
        self._on_change()
        return position if position is not None else 0

    def position(self, job: Job) -> int | None:
        with self._cv:
            return self._position(job)

    def withdraw(self, job: Job, outcome: Any) -> bool:
        """Take a waiting ``job`` out of the line and finish it with ``outcome``. False when it
        is no longer waiting (it runs or has finished): then it finishes on its own."""
        with self._cv:
            try:
                self._waiting.remove(job)
            except ValueError:
                return False
            self._finish(job, outcome)
        self._on_change()
        return True

    def waiting(self) -> int:
        """Jobs waiting for their turn."""
        with self._cv:
            return len(self._waiting)

    def __len__(self) -> int:
        """Jobs in the line, the running one included."""
        with self._cv:
            return len(self._waiting) + (self._running is not None)

    def stop(self, outcome: Any, timeout: float = 5.0) -> None:
        """Refuse new jobs, finish every waiting one with ``outcome``, let the worker end (the
        running job is told to stop by its own ``should_stop``)."""
        with self._cv:
            self._stopped = True
            left = list(self._waiting)
            self._waiting.clear()
            self._cv.notify_all()
            for job in left:
                self._finish(job, outcome)
        self._on_change()
        self._worker.join(timeout=timeout)

    # ----- the worker -----

    @staticmethod
    def _finish(job: Job, outcome: Any) -> None:
        job.outcome = outcome
        job.finished = True  # after the outcome: a waiter that sees it finished reads it

    def _position(self, job: Job) -> int | None:
        if job is self._running:
            return 0
        try:
            return self._waiting.index(job) + 1
        except ValueError:
            return None

    def _loop(self) -> None:
        while True:
            with self._cv:
                while not self._waiting and not self._stopped:
                    self._cv.wait()
                if self._stopped:
                    return
                job = self._running = self._waiting.popleft()
                job.started = time.monotonic()
            self._on_change()
            try:
                outcome = job.work()
            except BaseException as exc:  # work() answers its own errors; this is a last resort
                outcome = exc
            with self._cv:
                self._running = None
                self._finish(job, outcome)
            self._on_change()
