"""planner_node (node name ``planner``): plan trajectories on request, publish and record them.

Interfaces (docs/ros.md has the full table):
  service ~/plan               traj_gen_msgs/srv/PlanTrajectory
  action  ~/plan_trajectory    traj_gen_msgs/action/PlanTrajectory (feedback per stage, cancel)
  topics  ~/joint_trajectory, ~/base_trajectory, ~/ground_reaction_forces, ~/wrench/<foot>,
          ~/markers, ~/solve_stats, ~/request, /tf and /tf_static (tf2_msgs: scripts/
          bootstrap.sh or the colcon build makes it where it is missing), /robot_description,
          /traj_gen/trajectory_data

The node keeps only ROS: it parses the request, hands it to ``traj_gen.planning.serve`` (the
library, the prerequisites, the stage checkpoint, the solve and the recording), publishes the
recorded messages and answers. Requests are solved one at a time, first come first served
(traj_gen.ros.solve_queue): a request with a bad field is answered at once; every other one
waits its turn in a FIFO queue of at most ``max_queue`` waiting requests (a further one is
refused, "queue full: ..."). The solves run in the queue's worker thread. The service and
action callbacks are coroutines that wait for their job without holding an executor thread
(``solve_queue.NextWakeup``), so waiting clients, cancel requests and new goals are all served
while a solve runs. A waiting goal gets feedback with its place in the line and can be canceled
(it leaves the line); a service request that waits longer than its time limit is answered with
how long it waited, and a request that gets its turn solves with what is left of its time
limit.

Acceleration, deceleration and turn need the apex of a steady-state gait. Unless the request
names one (extras ``apex`` / ``apex_from``), ``serve`` resolves it inside the same request
(same lock, same cancel and time limit): from the library, else by solving the gait first
(its stages in the action feedback with ``solve: "prerequisite steady-state"``) and
recording it to the library. The response says where the apex came from.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from traj_gen_msgs.action import PlanTrajectory as PlanAction
from traj_gen_msgs.srv import PlanTrajectory

from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed, TrajGenError
from traj_gen.io import messages as layout
from traj_gen.io.library import DEFAULT_FOLDER, Library
from traj_gen.planning.prerequisites import pending
from traj_gen.planning.serve import Served, serve
from traj_gen.ros import convert
from traj_gen.ros.publishing import SolutionPublisher
from traj_gen.ros.solve_queue import TICK, Job, NextWakeup, QueueFull, SolveQueue
from traj_gen.trajectory import Trajectory

NODE_NAME = "planner"
# progress(stage, solve): solve = the requested task, or "prerequisite steady-state".
Progress = Callable[[Any, str], None]


@dataclass
class Outcome:
    success: bool
    message: str
    trajectory_id: str = ""
    mcap_path: str = ""
    stats: Any = None  # traj_gen_msgs/msg/SolveStats or None
    canceled: bool = False
    trajectory: Trajectory | None = None
    attempts: list = field(default_factory=list)

    def fill(self, response: Any) -> Any:
        response.success = self.success
        response.message = self.message
        response.trajectory_id = self.trajectory_id
        response.mcap_path = self.mcap_path
        if self.stats is not None:
            response.stats = self.stats
        return response


def task_names() -> list[str]:
    from traj_gen.tasks import TASKS

    return sorted(TASKS)


def canonical_task(name: str | None) -> str:
    """The registered task name, or InvalidRequest listing the allowed ones."""
    from traj_gen.tasks import get_task

    if not name:
        raise InvalidRequest("task", f"a task is required; allowed: {task_names()}")
    get_task(name)
    return name


def _param_key(task: str) -> str:
    return task.replace("-", "_")


QUEUED = "queued"  # Feedback.solve while a goal waits


class PlannerNode(Node):
    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameter("library_folder", str(DEFAULT_FOLDER))
        self.declare_parameter("use_library", True)
        self.declare_parameter("time_limit", 600.0)  # s, when the request says 0
        self.declare_parameter("backend", "auto")
        self.declare_parameter("final_eps", 0.0)  # 0 = the core's default (1e-4)
        self.declare_parameter("seeds", [0])  # when the request has none; [] = core default
        self.declare_parameter("max_seed_attempts", 5)
        self.declare_parameter("animate", True)  # play TF/wrench/markers in real time
        self.declare_parameter("solver_overrides_yaml", "")  # PlannerSettings overrides
        self.declare_parameter("max_queue", 4)  # requests that may wait behind the running one
        self.declare_parameter("seeding", "auto")  # auto | random | neighbour (planning.serve)
        for task in task_names():
            self.declare_parameter(f"default_nodes.{_param_key(task)}", 0)  # 0 = core default

        max_queue = int(self.param("max_queue"))
        if max_queue < 0:
            raise InvalidRequest("max_queue", f"must be >= 0 (requests waiting behind the "
                                 f"running one), got {max_queue}")
        self._busy = threading.Lock()  # run() is never entered twice (direct callers too)
        self._shutting_down = threading.Event()
        self._group = ReentrantCallbackGroup()
        self.publisher = SolutionPublisher(self)
        # /tf and /tf_static exist from the start (where tf2_msgs is installed), so a live
        # view (RViz, Foxglove, a tf2 listener) is matched before the first solution plays.
        for tf_topic in (layout.TF_TOPIC, layout.TF_STATIC_TOPIC):
            self.publisher.topics.publisher(tf_topic, layout.TYPES[tf_topic])
        # Wakes the executor whenever the line changes, so waiting callbacks see it at once;
        # the tick timer bounds how late a waiting service notices its time limit.
        self._wake = self.create_guard_condition(lambda: None, callback_group=self._group)
        self._tick = self.create_timer(TICK, lambda: None, callback_group=self._group)
        self.queue = SolveQueue(max_queue, on_change=self._wake_up)
        self.create_service(PlanTrajectory, "~/plan", self._on_plan,
                            callback_group=self._group)
        self._action = ActionServer(
            self, PlanAction, "~/plan_trajectory", execute_callback=self._on_goal,
            goal_callback=lambda _goal: GoalResponse.ACCEPT,
            cancel_callback=lambda _handle: CancelResponse.ACCEPT,
            callback_group=self._group)
        self.get_logger().info(f"planner ready; library {self.library.folder}")

    # ----- parameters -----

    def param(self, name: str) -> Any:
        return self.get_parameter(name).value

    @property
    def library(self) -> Library:
        return Library(self.param("library_folder"))

    def build_request(self, msg: Any) -> Any:
        """PlanRequest message -> validated core PlanRequest (node defaults fill the zeros).
        The apex of an acceleration, deceleration or turn may still be missing: every other
        field is checked, and ``serve`` resolves the apex (planning/prerequisites.py)."""
        from traj_gen.request import PlanRequest
        from traj_gen.tasks import get_task

        fields = convert.request_from_message(msg)
        fields["task"] = canonical_task(fields["task"])
        if fields["robot"] is None:  # "empty = the task's default" (PlanRequest.msg)
            fields["robot"] = get_task(fields["task"]).robot
        if fields["nodes"] is None:
            default = int(self.param(f"default_nodes.{_param_key(fields['task'])}"))
            fields["nodes"] = default or None
        if fields["time_limit"] is None:
            fields["time_limit"] = float(self.param("time_limit"))
        if fields["backend"] is None:
            fields["backend"] = str(self.param("backend"))
        if fields["final_eps"] is None and float(self.param("final_eps")) > 0:
            fields["final_eps"] = float(self.param("final_eps"))
        if fields["seeds"] is None and list(self.param("seeds")):
            fields["seeds"] = [int(s) for s in self.param("seeds")]
        fields["max_seed_attempts"] = int(self.param("max_seed_attempts"))
        request = PlanRequest.from_dict({k: v for k, v in fields.items() if v is not None})
        pending(request)  # validates (all but an apex still to be resolved)
        return request

    # ----- the work, shared by the service and the action -----

    def run(self, msg: Any, progress: Progress | None = None,
            should_stop: Callable[[], bool] | None = None, start: float | None = None
            ) -> Outcome:
        """Solve one request now (the queue's worker calls this; so may a test). ``start``
        (monotonic s): when the request's time limit began, if before now (a service request
        that waited in the queue); the solve gets what is left of it."""
        with self._busy:
            return self._run_guarded(msg, progress, should_stop, start)

    def _run_guarded(self, msg: Any, progress: Progress | None,
                     should_stop: Callable[[], bool] | None, start: float | None) -> Outcome:
        try:
            return self._run_locked(msg, progress, should_stop, start)
        except TrajGenError as exc:  # anything typed the core did not expect to raise here
            return Outcome(False, f"{type(exc).__name__}: {exc}")
        except Exception as exc:
            self.get_logger().error(f"planning failed unexpectedly: {exc!r}")
            return Outcome(False, f"internal error: {type(exc).__name__}: {exc}")

    def _run_locked(self, msg: Any, progress: Progress | None,
                    should_stop: Callable[[], bool] | None, start: float | None) -> Outcome:
        now = time.monotonic()
        start = now if start is None else min(start, now)
        try:
            request = self.build_request(msg)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {exc}")
        if request.time_limit > 0 and start + request.time_limit <= now:
            return Outcome(False, self._late_message(request.time_limit, now - start))
        stop = should_stop or (lambda: False)
        try:
            served = serve(request, self.library,
                           progress=progress, should_stop=lambda: (
                               self._shutting_down.is_set() or stop()),
                           solver_overrides=self.solver_overrides(),
                           use_library=bool(self.param("use_library")), started=start,
                           namespace=self.get_fully_qualified_name(),
                           log=self.get_logger().info, seeding=str(self.param("seeding")))
        except Cancelled as exc:
            return Outcome(False, f"canceled: {exc}", canceled=True)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {exc}")
        except SolveFailed as exc:
            return Outcome(False, f"solve failed: {exc}", attempts=exc.attempts)
        return self.deliver(served)

    def deliver(self, served: Served) -> Outcome:
        """Publish a served request's recorded messages and answer."""
        traj = served.trajectory
        wall_time = None if served.from_library else traj.request.get("wall_time")
        self.publisher.publish(served.records, animate=bool(self.param("animate")))
        stats = convert.solve_stats_message(traj, wall_time)
        how = "served from the library" if served.from_library \
            else f"solved in {stats.wall_time:.1f} s"
        message = (f"{traj.task}: {traj.n_nodes} nodes, {traj.duration:.3f} s, {how}, "
                   f"verified={stats.verified}")
        if served.note:
            message += f"; {served.note}"
        self.get_logger().info(f"{message}; recorded at {served.path}")
        return Outcome(True, message, served.trajectory_id, str(served.path), stats,
                       trajectory=traj)

    # ----- the queue -----

    def _wake_up(self) -> None:
        try:
            self._wake.trigger()
        except Exception:  # the node is being destroyed: nobody is waiting any more
            pass

    def _refuse_early(self, msg: Any) -> Outcome | None:
        """An answer for a request that need not wait its turn: a bad field is named at once."""
        try:
            self.build_request(msg)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {exc}")
        return None

    def _time_limit(self, msg: Any) -> float:
        """The request's time limit, s (the node's default when it says 0; 0 = none)."""
        limit = float(msg.time_limit)
        return limit if limit > 0 else float(self.param("time_limit"))

    @staticmethod
    def _late_message(limit: float, waited: float, place: int | None = None) -> str:
        where = f" (place {place} in the line)" if place else ""
        return (f"time_limit: {limit:g} s passed while the request waited {waited:.1f} s in "
                f"the queue{where}; nothing was solved. Ask again later, with a longer "
                "time_limit, or use the action (which waits without a limit and can be "
                "canceled)")

    @staticmethod
    def _waited_note(outcome: Outcome, job: Job) -> Outcome:
        if outcome.success and job.waited >= 0.5:
            outcome.message += f"; waited {job.waited:.1f} s in the queue"
        return outcome

    # ----- callbacks -----

    async def _on_plan(self, request: Any, response: Any) -> Any:
        """The service: wait for its turn within the request's time limit, then solve."""
        msg = request.request
        early = self._refuse_early(msg)
        if early is not None:
            return early.fill(response)
        job = Job(work=lambda: self.run(msg, start=job.submitted), label=msg.task)
        try:
            self.queue.submit(job)
        except (QueueFull, RuntimeError) as exc:
            return Outcome(False, str(exc)).fill(response)
        limit = self._time_limit(msg)
        while not job.finished:
            if limit > 0 and job.started is None and time.monotonic() - job.submitted > limit:
                place = self.queue.position(job)
                late = Outcome(False, self._late_message(limit, job.waited, place))
                if self.queue.withdraw(job, late):
                    break
            await NextWakeup()
        return self._waited_note(job.outcome, job).fill(response)

    async def _on_goal(self, goal_handle: Any) -> Any:
        """The action: wait in the line (feedback: the place in it; cancel: leave it), then
        solve with feedback per stage."""
        msg = goal_handle.request.request
        early = self._refuse_early(msg)
        if early is not None:
            goal_handle.abort()
            return early.fill(PlanAction.Result())
        job = Job(work=lambda: self._solve_goal(goal_handle), label=msg.task)
        try:
            self.queue.submit(job)
        except (QueueFull, RuntimeError) as exc:
            self.get_logger().warning(f"goal refused: {exc}")
            goal_handle.abort()
            return Outcome(False, str(exc)).fill(PlanAction.Result())
        reported = None
        while not job.finished:
            place = self.queue.position(job)
            if place and place != reported:  # waiting, and the line moved: say where it is
                feedback = PlanAction.Feedback()
                feedback.queue_position = place
                feedback.solve = QUEUED
                goal_handle.publish_feedback(feedback)
                reported = place
            if place and goal_handle.is_cancel_requested:
                gone = Outcome(False, f"canceled while waiting in the queue (place {place}); "
                               "nothing was solved", canceled=True)
                if self.queue.withdraw(job, gone):
                    break
            await NextWakeup()
        outcome = job.outcome
        result = self._waited_note(outcome, job).fill(PlanAction.Result())
        if outcome.canceled and goal_handle.is_cancel_requested:
            if job.started is not None:
                result.message = "canceled"
            goal_handle.canceled()
        elif outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def _solve_goal(self, goal_handle: Any) -> Outcome:
        """Solve a goal whose turn has come (in the queue's worker), feedback per stage."""
        seeds = list(goal_handle.request.request.seeds) or [int(s) for s in self.param("seeds")]
        state = {"seed_index": 0, "elapsed": 0.0, "last_index": -1, "solve": None}
        stage_count = self._stage_count(goal_handle.request.request.final_eps)

        def progress(stage: Any, solve: str) -> None:
            if solve != state["solve"]:  # a prerequisite first, then the request: own seeds
                state.update(solve=solve, seed_index=0, last_index=-1)
            elif stage.index <= state["last_index"]:  # the ladder restarted: the next seed
                state["seed_index"] += 1
            state["last_index"] = stage.index
            state["elapsed"] += float(stage.wall_time)
            seed = seeds[min(state["seed_index"], len(seeds) - 1)] if seeds else 0
            feedback = PlanAction.Feedback()
            feedback.stage = convert.stage_message(stage, seed=seed, stage_count=stage_count,
                                                   elapsed=state["elapsed"])
            feedback.solve = solve
            goal_handle.publish_feedback(feedback)

        # The action's time limit counts from here: a waiting goal can be canceled instead.
        return self.run(goal_handle.request.request, progress,
                        lambda: goal_handle.is_cancel_requested)

    def solver_overrides(self) -> dict[str, Any] | None:
        """The solver_overrides_yaml parameter as PlannerSettings overrides (None: none)."""
        import yaml

        text = str(self.param("solver_overrides_yaml") or "").strip()
        if not text:
            return None
        overrides = yaml.safe_load(text)
        if not isinstance(overrides, dict):
            raise InvalidRequest("solver_overrides_yaml", "must be a YAML mapping")
        return overrides

    def _stage_count(self, final_eps: float) -> int:
        try:
            from traj_gen.optimize.ladder import schedule, with_final_eps
            from traj_gen.planning.planner import PlannerSettings

            cfg = PlannerSettings.load(self.solver_overrides()).ladder
            return len(schedule(with_final_eps(cfg, float(final_eps) or 1e-4)))
        except Exception:  # a count for feedback only
            return 0

    def stop_solving(self) -> None:
        """The running solve stops at its next check (before the executor is shut down:
        a callback that solves would hold it up)."""
        self._shutting_down.set()

    def shutdown(self) -> None:
        self.stop_solving()
        self.queue.stop(Outcome(False, "canceled: the planner is shutting down", canceled=True))
        self.publisher.stop()
        self._action.destroy()


def main(args: list[str] | None = None) -> None:
    from traj_gen.ros.spin import run_node

    run_node(PlannerNode, threads=4, args=args)


if __name__ == "__main__":
    main()
