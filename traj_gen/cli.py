"""``traj-gen``: the command line over the core (no ROS needed).

    traj-gen plan monopod-hop --friction cone --mu 0.2 --seed 3 [--nodes 50]
             [--final-eps 1e-4] [--backend auto] [--out FILE.npz]
    traj-gen plan turn --target-speed 2 --turn-angle 45 [--library DIR] [--set apex_from=FILE]
    traj-gen run config/experiments/EXPERIMENT.yaml [--seeds 0 1 2] [--out DIR]
    traj-gen report DIR... [--out FILE.md]
    traj-gen replay FILE.mcap [--rate R]

Subcommands are argparse subparsers; each has a small ``_cmd_<name>`` function. Defaults come
from config/experiments/<task>.yaml, then the command line overrides them.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from typing import Any

from traj_gen.errors import Cancelled, InvalidRequest, SolveFailed
from traj_gen.io.library import DEFAULT_FOLDER as DEFAULT_LIBRARY
from traj_gen.planning.progress import format_problem_size, format_stage, heartbeat_printer, say
from traj_gen.planning.solver_process import use_one_blas_thread
from traj_gen.trajectory import StageStats

EXIT_OK, EXIT_FAILED, EXIT_INVALID, EXIT_CANCELLED = 0, 1, 2, 130

PLAN_EPILOG = """\
acceleration, deceleration and turn start or end at the apex of the steady-state gait at the
same speed, N, friction, mu and final eps. Unless --set apex_from=FILE (.npz or .mcap) names
it, the apex is taken from the trajectory library (--library, the planner node's default
folder), else that gait is solved first and recorded there, so the next plan reuses it."""


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="traj-gen", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    plan = sub.add_parser("plan", help="plan one trajectory through the epsilon ladder",
                          epilog=PLAN_EPILOG,
                          formatter_class=argparse.RawDescriptionHelpFormatter)
    plan.add_argument("task", help="task name, e.g. monopod-hop")
    plan.add_argument("--friction", choices=("cone", "pyramid"))
    plan.add_argument("--mu", type=float)
    plan.add_argument("--seed", type=int, action="append", dest="seeds",
                      help="seed to try (repeatable; default: the preset's list)")
    plan.add_argument("--nodes", type=int)
    plan.add_argument("--final-eps", type=float)
    plan.add_argument("--target-speed", type=float, help="m/s (biped tasks)")
    plan.add_argument("--turn-angle", type=float,
                      help="deg, turn only: positive = right (heading decreasing)")
    plan.add_argument("--max-seed-attempts", type=int)
    plan.add_argument("--time-limit", type=float, help="s, 0 = none")
    plan.add_argument("--backend")
    plan.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                      help="task parameter (yaml value), e.g. --set flight_time=0.1 or "
                      "--set apex_from=steady.npz")
    plan.add_argument("--library", default=str(DEFAULT_LIBRARY),
                      help="trajectory library: the request (and the apex of acceleration, "
                      "deceleration and turn) is looked up there, and what is solved is "
                      "recorded there (default: %(default)s)")
    plan.add_argument("--out", help="write the Trajectory here (.npz)")
    plan.add_argument("--no-lookup", action="store_true",
                      help="solve the request (and its prerequisite) even when the library "
                      "holds them; what is solved is still recorded there")
    plan.add_argument("--seeding", choices=("auto", "random", "neighbour"), default="auto",
                      help="auto: start from the nearest solved neighbour in the library "
                      "when one is within reach (config/neighbours.yaml), else from the "
                      "random seeds; random: always the seeds; neighbour: only a neighbour "
                      "(default: %(default)s)")
    plan.add_argument("--checkpoint", metavar="FILE",
                      help="save the ladder here after every solved stage, and go on from "
                      "its last solved stage when FILE holds this problem (a stopped or "
                      "killed plan); with more than one seed to try, FILE.seed<k> per "
                      "seed; removed once the plan succeeds (default: the library's "
                      "checkpoint of this request)")
    plan.set_defaults(func=_cmd_plan)
    # The replay runner imports rclpy only when it runs, so `plan` works without ROS.
    from traj_gen.experiments.cli import (
        add_report_subparser,
        add_run_subparser,
        add_stitch_subparser,
    )
    from traj_gen.ros.replay import add_replay_subparser

    add_run_subparser(sub)
    add_report_subparser(sub)
    add_stitch_subparser(sub)
    add_replay_subparser(sub)
    return p


def build_request(args: argparse.Namespace) -> Any:
    """Preset (config/experiments/<task>.yaml) overridden by the command line."""
    import yaml

    from traj_gen.optimize.settings import experiment_preset
    from traj_gen.request import PlanRequest

    preset = experiment_preset(args.task)
    fields = dict(preset.get("request") or {})
    fields["task"] = args.task
    # Tasks without a preset file of their own still know their robot.
    from traj_gen.tasks import get_task

    fields.setdefault("robot", get_task(args.task).robot)
    extras = dict(preset.get("task") or {})
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            raise InvalidRequest("--set", f"expected KEY=VALUE, got {item!r}")
        extras[key.strip()] = yaml.safe_load(value)
    fields["extras"] = extras
    cli = {"friction": args.friction, "mu": args.mu, "seeds": args.seeds,
           "nodes": args.nodes, "final_eps": args.final_eps,
           "target_speed": args.target_speed, "turn_angle": args.turn_angle,
           "max_seed_attempts": args.max_seed_attempts,
           "time_limit": args.time_limit, "backend": args.backend}
    fields.update({k: v for k, v in cli.items() if v is not None})
    return PlanRequest.from_dict(fields)


def _cmd_plan(args: argparse.Namespace) -> int:
    from traj_gen.io.library import Library
    from traj_gen.optimize.verify import format_report
    from traj_gen.planning.serve import serve

    request = build_request(args)
    t0 = time.monotonic()
    print(f"planning {request.task} ({request.robot}, {request.friction}, mu = {request.mu:g}, "
          f"N = {request.nodes}, final eps = {request.final_eps:g}, seeds {request.seeds})",
          flush=True)

    def progress(s: StageStats, solve: str) -> None:
        label = "" if solve == request.task else f"[{solve}] "
        print(label + format_stage(s, time.monotonic() - t0), flush=True)

    def log(text: str) -> None:
        print(text, flush=True)

    try:
        served = serve(request, Library(args.library), progress=progress,
                       heartbeat=heartbeat_printer("running", say),
                       checkpoint=args.checkpoint, use_library=not args.no_lookup, log=log,
                       seeding=args.seeding)
    except SolveFailed as exc:
        print(f"FAILED: {exc}", file=sys.stderr)
        return EXIT_FAILED
    traj, note = served.trajectory, served.note
    used = traj.request.get("checkpoint") or {}
    if args.checkpoint and used.get("ignored") not in (None, "none saved"):
        print(f"{args.checkpoint} not used: {used['ignored']}")
    started = traj.request.get("start") or {}
    how = "served from the library" if served.from_library \
        else "the neighbour start succeeded" if started.get("used") \
        else f"seed {traj.request.get('seed_used')} succeeded"
    print(f"{how}: duration {traj.duration:.4f} s, total {time.monotonic() - t0:.1f} s"
          + (f"; {note}" if note else "") + f"; recorded at {served.path}")
    print(format_problem_size(traj.problem_size))
    print(format_report(traj.verification))
    if args.out:
        path = traj.save(args.out)
        print(f"saved {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    use_one_blas_thread()  # a plan of one seed is solved in this process
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except InvalidRequest as exc:
        print(f"invalid request: {exc}", file=sys.stderr)
        return EXIT_INVALID
    except Cancelled as exc:
        print(f"cancelled: {exc}", file=sys.stderr)
        return EXIT_CANCELLED


if __name__ == "__main__":
    sys.exit(main())
