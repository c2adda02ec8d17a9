"""``traj-gen run`` and ``traj-gen report``: multi-seed experiments from presets, and their report.

    traj-gen run config/experiments/biped_steady_2ms.yaml [--seeds 0 1 2] [--nodes N]
                 [--final-eps E] [--workers 2] [--out DIR] [--apex-from FILE] [--library DIR]
                 [--resume]
    traj-gen report DIR... [--out docs/results/X.md] [--no-plots]

Hooked into traj_gen/cli.py (``_parser``: ``add_run_subparser(sub)``,
``add_report_subparser(sub)``); ``python -m traj_gen.experiments_cli run ...`` works the same.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

EXIT_OK, EXIT_FAILED, EXIT_INVALID = 0, 1, 2


def add_run_subparser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("run", help="run a preset's seeds (config/experiments/*.yaml)")
    p.add_argument("preset", help="config/experiments/<name>.yaml")
    p.add_argument("--seeds", type=int, nargs="+", help="seeds (default: the preset's)")
    p.add_argument("--nodes", type=int, help="N (default: the preset's)")
    p.add_argument("--final-eps", type=float, help="last eps of the ladder")
    p.add_argument("--workers", type=int, help="parallel seeds (default: min(2, cores))")
    p.add_argument("--out", help="output folder (default: results/<preset name>)")
    p.add_argument("--apex-from", help="steady-state trajectory (.npz/.mcap) for the apex")
    p.add_argument("--library", help="io Library folder searched for prerequisites "
                   "(a solved one is recorded there)")
    p.add_argument("--resume", action="store_true",
                   help="read seeds already saved in --out back instead of re-solving them")
    p.set_defaults(func=cmd_run)
    return p


def add_report_subparser(subparsers: Any) -> argparse.ArgumentParser:
    p = subparsers.add_parser("report", help="markdown report of experiment folders")
    p.add_argument("dirs", nargs="+", help="experiment output folders (with results.json)")
    p.add_argument("--out", default="report.md", help="markdown file to write")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=cmd_report)
    return p


def cmd_run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from traj_gen.runner import default_resolver, load_experiment, run_experiment

    exp = load_experiment(args.preset)
    if args.apex_from:
        exp.request = replace(exp.request, extras={**exp.request.extras,
                                                   "apex_from": args.apex_from})
    out = Path(args.out or Path("results") / exp.name)
    resolver = default_resolver(search=[out, out.parent], library=args.library, save_to=out)
    index = run_experiment(exp, out, seeds=args.seeds, nodes=args.nodes,
                           final_eps=args.final_eps, workers=args.workers, resolver=resolver,
                           resume=args.resume)
    return EXIT_OK if index["success_count"] > 0 else EXIT_FAILED


def cmd_report(args: argparse.Namespace) -> int:
    from traj_gen.report import write_report

    path = write_report(args.dirs, args.out, plots=not args.no_plots,
                        command=" ".join(["traj-gen", *sys.argv[1:]]) if sys.argv else "")
    print(f"wrote {path}")
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    from traj_gen.errors import InvalidRequest

    parser = argparse.ArgumentParser(prog="traj-gen", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    add_run_subparser(sub)
    add_report_subparser(sub)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except InvalidRequest as exc:
        print(f"invalid request: {exc}", file=sys.stderr)
        return EXIT_INVALID


if __name__ == "__main__":
    sys.exit(main())
