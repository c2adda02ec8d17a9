"""The Chapter 4 experiment at full size: monopod hop, cone vs pyramid, mu 0.2 and 1.0, seeds.

    python -m bench.chapter4 [--out build/chapter4] [--seeds 0 1 2] [--timeout 1200]

Each run is `traj-gen plan monopod-hop ...` in its own process (a crash or hang is contained,
timings are per process); its log and trajectory (.npz) land in the output folder, and a run
whose .npz or .failed marker exists is not run again (resumable). Then
`python -m bench.chapter4_report build/chapter4` writes docs/results/chapter4.md.
"""

from __future__ import annotations

import argparse
import itertools
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_name(friction: str, mu: float, seed: int) -> str:
    return f"{friction}_mu{mu:g}_seed{seed}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "build" / "chapter4")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--mu", type=float, nargs="+", default=[0.2, 1.0])
    parser.add_argument("--friction", nargs="+", default=["cone", "pyramid"])
    parser.add_argument("--nodes", type=int, default=50)
    parser.add_argument("--final-eps", type=float, default=1e-4)
    parser.add_argument("--timeout", type=float, default=1200.0, help="s per run")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)

    # Seeds outermost, so an interrupted run still has every model on the first seeds.
    for seed, mu, friction in itertools.product(args.seeds, args.mu, args.friction):
        name = run_name(friction, mu, seed)
        npz, failed = args.out / f"{name}.npz", args.out / f"{name}.failed"
        if npz.exists() or failed.exists():
            continue
        cmd = [sys.executable, "-m", "traj_gen.cli", "plan", "monopod-hop",
               "--friction", friction, "--mu", str(mu), "--seed", str(seed),
               "--max-seed-attempts", "1", "--nodes", str(args.nodes),
               "--final-eps", str(args.final_eps), "--out", str(npz)]
        start = time.monotonic()
        with open(args.out / f"{name}.log", "w") as log:
            log.write(" ".join(cmd) + "\n")
            log.flush()
            try:
                code = subprocess.call(cmd, stdout=log, stderr=subprocess.STDOUT,
                                       timeout=args.timeout, cwd=ROOT)
            except subprocess.TimeoutExpired:
                code = -1
            wall = time.monotonic() - start
            log.write(f"\nexit {code} wall {wall:.1f} s\n")
        if code != 0 or not npz.exists():
            failed.write_text(f"exit {code} after {wall:.1f} s\n")
        print(f"{name}: exit {code}, {wall:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
