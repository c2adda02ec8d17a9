"""planner_node (node name ``planner``): plan trajectories on request, publish and record them.

Interfaces (docs/ros.md has the full table):
  service ~/plan               traj_gen_msgs/srv/PlanTrajectory
  action  ~/plan_trajectory    traj_gen_msgs/action/PlanTrajectory (feedback per stage, cancel)
  topics  ~/joint_trajectory, ~/base_trajectory, ~/ground_reaction_forces, ~/wrench/<foot>,
          ~/markers, ~/solve_stats, ~/request, /tf (when tf2_msgs is installed),
          /robot_description, /traj_gen/trajectory_data

The node is thin: it parses the request, calls traj_gen.optimize.planner.plan, converts and
records. Solves run in the executor's worker threads (reentrant callback group with a
MultiThreadedExecutor), so the node stays responsive; one lock makes sure two requests are
never interleaved (the second is refused with "busy").

Acceleration, deceleration and turn need the apex of a steady-state gait. Unless the request
names one (extras ``apex`` / ``apex_from``), traj_gen.prerequisites resolves it inside the same
request (same lock, same cancel and time limit): from the library, else by solving the gait
first (its stages in the action feedback with ``solve: "prerequisite steady-state"``) and
recording it to the library. The response says where the apex came from.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from traj_gen_msgs.action import PlanTrajectory as PlanAction
from traj_gen_msgs.srv import PlanTrajectory

from traj_gen import prerequisites
from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed, TrajGenError
from traj_gen.io.library import DEFAULT_FOLDER, Library, trajectory_id
from traj_gen.io.mcap_io import McapReadError, read_trajectory_with_info
from traj_gen.ros import convert
from traj_gen.ros.publishing import SolutionPublisher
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
        for task in task_names():
            self.declare_parameter(f"default_nodes.{_param_key(task)}", 0)  # 0 = core default

        self._busy = threading.Lock()
        self._shutting_down = threading.Event()
        self._group = ReentrantCallbackGroup()
        self.publisher = SolutionPublisher(self)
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
        field is checked, and ``run`` resolves the apex (traj_gen.prerequisites)."""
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
        prerequisites.pending(request)  # validates (all but an apex still to be resolved)
        return request

    # ----- the work, shared by the service and the action -----

    def run(self, msg: Any, progress: Progress | None = None,
            should_stop: Callable[[], bool] | None = None) -> Outcome:
        if not self._busy.acquire(blocking=False):
            return Outcome(False, "busy: another request is being planned; try again when it "
                           "finishes (requests are never interleaved)")
        try:
            return self._run_locked(msg, progress, should_stop)
        except TrajGenError as exc:  # anything typed the core did not expect to raise here
            return Outcome(False, f"{type(exc).__name__}: {exc}")
        except Exception as exc:
            self.get_logger().error(f"planning failed unexpectedly: {exc!r}")
            return Outcome(False, f"internal error: {type(exc).__name__}: {exc}")
        finally:
            self._busy.release()

    def _run_locked(self, msg: Any, progress: Progress | None,
                    should_stop: Callable[[], bool] | None) -> Outcome:
        from traj_gen.optimize.planner import plan
        from traj_gen.runner import request_key, solve_label

        start = time.monotonic()
        try:
            request = self.build_request(msg)
            pres = prerequisites.pending(request)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {exc}")
        stop = should_stop or (lambda: False)
        # The time limit covers the whole request, a prerequisite solve included.
        deadline = start + request.time_limit if request.time_limit > 0 else None

        def stopping() -> bool:
            late = deadline is not None and time.monotonic() > deadline + 1.0
            return self._shutting_down.is_set() or stop() or late

        tally = {"iterations": 0}
        solving = {"label": request.task}  # which solve an error or a stage belongs to

        def counting(stage: Any) -> None:  # iterations of every stage of every seed tried
            if solving["label"] == request.task:  # a prerequisite's are in its own recording
                tally["iterations"] += int(stage.iterations)
            if progress is not None:
                progress(stage, solving["label"])

        def solve(req: Any) -> Trajectory:
            return plan(req, progress=counting, should_stop=stopping,
                        settings=self.solver_settings(req.robot))

        def solve_prerequisite(pre: Any) -> Trajectory:
            solving["label"] = solve_label(pre)
            try:
                return solve(pre)
            finally:
                solving["label"] = request.task

        note = prerequisites.apex_note(request)
        library = self.library
        use_library = bool(self.param("use_library"))
        try:
            if pres:
                resolved = prerequisites.resolve(
                    request, pres, library, solve_prerequisite, log=self.get_logger().info,
                    namespace=self.get_fully_qualified_name(), use_library=use_library)
                request, note = resolved.request, resolved.note
                if deadline is not None:
                    left = deadline - time.monotonic()
                    if left <= 0:
                        return Outcome(False, f"time_limit: {request.time_limit:g} s used up "
                                       f"by the prerequisite ({note}); ask again (it is in "
                                       "the library now) or give a longer time_limit")
                    request = replace(request, time_limit=left)  # not part of the id
        except Cancelled as exc:
            return Outcome(False, f"canceled: {exc} ({solving['label']})", canceled=True)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {solving['label']}: {exc}")
        except SolveFailed as exc:
            return Outcome(False, f"solve failed: {solving['label']}: {exc}",
                           attempts=exc.attempts)
        identity = request.to_dict()
        tid = trajectory_id(identity)
        if use_library:
            found = library.find(tid)
            if found is not None:
                try:
                    traj, info = read_trajectory_with_info(found)
                    return self.deliver(traj, tid, found, int(info.get("stamp_ns", 0)) or None,
                                        served=True, note=note)
                except McapReadError as exc:
                    self.get_logger().warning(f"library file unreadable, solving again: {exc}")

        after = f" ({note})" if pres else ""  # the prerequisite stays recorded for next time
        try:
            traj = solve(request)
        except Cancelled as exc:
            return Outcome(False, f"canceled: {exc}{after}", canceled=True)
        except InvalidRequest as exc:
            return Outcome(False, f"invalid request: {exc}")
        except SolveFailed as exc:
            return Outcome(False, f"solve failed: {exc}{after}", attempts=exc.attempts)
        wall = time.monotonic() - start
        traj.request = {**traj.request, "wall_time": wall,
                        "iterations_all_seeds": tally["iterations"]}
        path = library.path_for(request.task, tid)
        return self.deliver(traj, tid, path, None, served=False, wall_time=wall, note=note,
                            problem_key=request_key(request))

    def deliver(self, traj: Trajectory, tid: str, path: Path, stamp_ns: int | None,
                served: bool, wall_time: float | None = None, note: str = "",
                problem_key: str = "") -> Outcome:
        """Record (unless ``served`` from the library), publish, answer. ``note``: where the
        apex came from; ``problem_key`` (runner.request_key) is indexed with a new file."""
        ns = self.get_fully_qualified_name()
        stamp_ns = stamp_ns or time.time_ns()
        records = convert.trajectory_messages(traj, stamp_ns, ns, tid, wall_time)
        if not served:
            self.library.record(traj, tid, path, stamp_ns=stamp_ns, namespace=ns,
                                wall_time=wall_time, records=records,
                                problem_key=problem_key)
        self.publisher.publish(records, animate=bool(self.param("animate")))
        stats = convert.solve_stats_message(traj, wall_time)
        how = "served from the library" if served else f"solved in {stats.wall_time:.1f} s"
        message = (f"{traj.task}: {traj.n_nodes} nodes, {traj.duration:.3f} s, {how}, "
                   f"verified={stats.verified}")
        if note:
            message += f"; {note}"
        self.get_logger().info(f"{message}; recorded at {path}")
        return Outcome(True, message, tid, str(path), stats, trajectory=traj)

    # ----- callbacks -----

    def _on_plan(self, request: Any, response: Any) -> Any:
        return self.run(request.request).fill(response)

    def _on_goal(self, goal_handle: Any) -> Any:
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

        outcome = self.run(goal_handle.request.request, progress,
                           lambda: goal_handle.is_cancel_requested)
        result = outcome.fill(PlanAction.Result())
        if outcome.canceled and goal_handle.is_cancel_requested:
            result.message = "canceled"
            goal_handle.canceled()
        elif outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    def solver_settings(self, robot: str | None = None) -> Any:
        """PlannerSettings with the solver_overrides_yaml parameter applied, for ``robot``
        (None = defaults: plan() then loads the robot's own)."""
        import yaml

        from traj_gen.optimize.planner import PlannerSettings

        text = str(self.param("solver_overrides_yaml") or "").strip()
        if not text:
            return None
        overrides = yaml.safe_load(text)
        if not isinstance(overrides, dict):
            raise InvalidRequest("solver_overrides_yaml", "must be a YAML mapping")
        return PlannerSettings.load(overrides, robot=robot)

    def _stage_count(self, final_eps: float) -> int:
        try:
            from traj_gen.optimize.ladder import schedule, with_final_eps
            from traj_gen.optimize.planner import PlannerSettings

            cfg = (self.solver_settings() or PlannerSettings.load()).ladder
            return len(schedule(with_final_eps(cfg, float(final_eps) or 1e-4)))
        except Exception:  # a count for feedback only
            return 0

    def shutdown(self) -> None:
        self._shutting_down.set()
        self.publisher.stop()
        self._action.destroy()


def main(args: list[str] | None = None) -> None:
    from traj_gen.ros.spin import run_node

    run_node(PlannerNode, threads=4, args=args)


if __name__ == "__main__":
    main()
