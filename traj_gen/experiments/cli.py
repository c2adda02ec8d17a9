"""``traj-gen run`` and ``traj-gen report``: experiment grids from presets, and their report.

    traj-gen run PRESET [PRESET ...] [--seeds 0 1 2] [--nodes N] [--final-eps E] [--out DIR]
                 [--scheduler tcp://HOST:PORT | --cluster slurm --jobs K | --workers W]
                 [--apex-from FILE] [--library DIR] [--resume] [--grid-config FILE]
                 [--job-script] [--no-progress]
    traj-gen report DIR... [--out docs/results/X.md] [--no-plots]
    traj-gen stitch DIR... --out DIR [--join-tolerance TOL] [--no-animation]

A PRESET is a file (config/experiments/biped_steady_2ms.yaml) or its name (biped_steady_2ms).
Every (preset, seed) is a Dask task (experiments/grid.py); experiment X lands in DIR/X/. Hooked
into traj_gen/cli.py (``_parser``: ``add_run_subparser(sub)``, ``add_report_subparser(sub)``);
``python -m traj_gen.experiments.cli run ...`` works the same.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from traj_gen.errors import InvalidRequest

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


def add_run_subparser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("run", help="run presets' seeds as a Dask grid "
                              "(config/experiments/*.yaml; docs/grids.md)")
    p.add_argument("presets", nargs="+", metavar="PRESET",
                   help="config/experiments/<name>.yaml, or just <name>")
    p.add_argument("--seeds", type=int, nargs="+", help="seeds (default: each preset's)")
    p.add_argument("--nodes", type=int, help="N (default: each preset's)")
    p.add_argument("--final-eps", type=float, help="last eps of the ladder")
    p.add_argument("--out", default="results",
                   help="grid folder; experiment X goes to OUT/X (default: %(default)s)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", help="address of a running Dask scheduler, "
                       "e.g. tcp://HOST:8786 (default: an embedded LocalCluster)")
    where.add_argument("--cluster", choices=("local", "slurm"), default="local",
                       help="start the workers: here (default) or as SLURM jobs")
    p.add_argument("--jobs", type=int, help="SLURM jobs to start (--cluster slurm)")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes "
                   "(default: config/grid.yaml, else one per core)")
    p.add_argument("--grid-config", help="cluster settings (default: config/grid.yaml)")
    p.add_argument("--job-script", action="store_true",
                   help="with --cluster slurm: print the SLURM job script and exit")
    p.add_argument("--apex-from", help="steady-state trajectory (.npz/.mcap) for the apex of "
                   "every acceleration, deceleration and turn preset")
    p.add_argument("--library", help="io Library folder: prerequisites are looked up there, "
                   "and every solution is recorded there")
    p.add_argument("--resume", action="store_true",
                   help="read seeds already saved in OUT back instead of re-solving them, "
                   "and keep the seeds OUT records as failed (not at a time limit) as tried")
    p.add_argument("--retry-failed", action="store_true",
                   help="with --resume: solve the seeds OUT records as failed again")
    p.add_argument("--no-progress", action="store_true", help="log lines, no progress bar")
    p.set_defaults(func=cmd_run)
    return p


def add_report_subparser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("report", help="markdown report of experiment folders")
    p.add_argument("dirs", nargs="+", help="experiment output folders (with results.json)")
    p.add_argument("--out", default="report.md", help="markdown file to write")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=cmd_report)
    return p


def add_stitch_subparser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("stitch", help="stitch the optima of experiment folders into "
                              "one long horizon; a steady-state folder gives the seed its "
                              "neighbours' apex came from (experiments/stitched_runs.py)")
    p.add_argument("dirs", nargs="+", help="experiment folders (with results.json), in order")
    p.add_argument("--out", required=True, help="folder to write stitched.npz/.json into")
    p.add_argument("--join-tolerance", type=float, help="max state gap at a join (SI)")
    p.add_argument("--no-animation", action="store_true", help="skip the GIF")
    p.set_defaults(func=cmd_stitch)
    return p


def cmd_stitch(args: argparse.Namespace) -> int:
    from traj_gen.experiments.stitched_runs import stitch_runs

    rec = stitch_runs(args.dirs, args.out, animation=not args.no_animation,
                      join_tolerance=args.join_tolerance)
    fit = rec["summary"].get("sliding_mass") or {}
    print(f"stitched {len(rec['segments'])} segments, {rec['duration_s']:.3f} s -> "
          f"{args.out}; sliding-mass fit R^2 {fit.get('r_squared', float('nan')):.3f}")
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from traj_gen.experiments.cluster import load_config, open_client, slurm_cluster
    from traj_gen.experiments.grid import run_grid
    from traj_gen.experiments.presets import load_experiment

    if args.job_script:
        if args.cluster != "slurm":
            raise InvalidRequest("--job-script", "only with --cluster slurm")
        with slurm_cluster(load_config(args.grid_config)["slurm"]) as cluster:
            print(cluster.job_script())
        return EXIT_OK
    changes: dict[str, Any] = {}
    if args.seeds is not None:
        changes["seeds"] = list(args.seeds)
    if args.nodes is not None:
        changes["nodes"] = int(args.nodes)
    if args.final_eps is not None:
        changes["final_eps"] = float(args.final_eps)
    experiments = []
    for preset in args.presets:
        exp = load_experiment(preset)
        exp.request = replace(exp.request, **changes)
        if args.apex_from and exp.prerequisites():
            exp.request = replace(exp.request, extras={**exp.request.extras,
                                                       "apex_from": args.apex_from})
        experiments.append(exp)
    with open_client(args.scheduler, args.cluster, args.jobs, args.workers,
                     args.grid_config) as (client, label):
        summary = run_grid(experiments, args.out, client, resume=args.resume,
                           retry_failed=args.retry_failed, library=args.library,
                           progress=not args.no_progress, cluster_label=label)
    ok = all(i["success_count"] > 0 for i in summary["experiments"].values())
    return EXIT_OK if ok else EXIT_FAILED


def cmd_report(args: argparse.Namespace) -> int:
    from traj_gen.experiments.report import write_report

    path = write_report(args.dirs, args.out, plots=not args.no_plots,
                        command=" ".join(["traj-gen", *sys.argv[1:]]) if sys.argv else "")
    print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="traj-gen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    add_run_subparser(sub)
    add_report_subparser(sub)
    add_stitch_subparser(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except InvalidRequest as exc:
        print(f"invalid request: {exc}", file=sys.stderr)
        return EXIT_INVALID


if __name__ == "__main__":
    sys.exit(main())
