"""Measure the model layer: ``python -m traj_gen.model [--fresh] [robot ...]``.

--fresh derives into a new temporary cache directory (from-scratch timing); then a second,
cached load is timed. Prints derivation time, cached load time and eom operation counts.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

from traj_gen.model.robot import load_robot


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m traj_gen.model", description=__doc__)
    ap.add_argument("robots", nargs="*", default=["monopod", "biped"])
    ap.add_argument("--fresh", action="store_true", help="derive into an empty temp cache")
    args = ap.parse_args(argv)
    if args.fresh:
        os.environ["TRAJ_GEN_CACHE"] = tempfile.mkdtemp(prefix="traj_gen_cache_")
    for name in args.robots:
        t0 = time.perf_counter()
        first = load_robot(name)
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        load_robot(name)
        t_cached = time.perf_counter() - t0
        s = first.stats
        how = "cached" if s["from_cache"] else "derived"
        print(f"{name}: first load {t_first:.2f} s ({how}; derive {s['derive_s']:.2f} s of which "
              f"trigsimp M {s['simplify_s']:.2f} s, codegen {s['codegen_s']:.2f} s), "
              f"cached load {t_cached * 1000:.1f} ms, eom count_ops {s['eom_count_ops']} "
              f"({s['eom_count_ops_after_cse']} after cse, {s['eom_cse_temporaries']} "
              f"temporaries), M count_ops {s['mass_matrix_count_ops']}")


if __name__ == "__main__":
    main()
