"""bench/benchmark_page.py's targets from hand-made job records (no solves).

The speedup over a settings variant is the median over the seeds both solved of variant
time / today's time, and success is compared on the variant's seeds only.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's bench package, however pytest was started

from bench import benchmark_page as report  # noqa: E402

STEADY = {"robot": "biped", "task": "steady-state", "nodes": 100, "final_eps": 1e-4,
          "friction": "cone", "mu": 0.2}
GOALS = {"steady_median_s": 240.0, "speedup_vs_legacy": 6.0}


def _solve(backend: str, seed: int, ladder_s: float, success: bool = True) -> dict[str, Any]:
    return {"kind": "solve", "case": "biped-steady-2ms", "backend": backend, "seed": seed,
            "request": STEADY, "success": success, "ladder_s": ladder_s, "iterations": 100}


def _rows(runs: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    summary = report.summarize(runs, {"targets": GOALS})
    return {r["target"].split(" (")[0]: r for r in summary["targets"]
            if r["target"].endswith(", casadi)")}  # today's rows, not the variant's


def test_speedup_is_the_median_of_per_seed_ratios_on_seeds_both_solved() -> None:
    runs = [_solve("casadi", 0, 200.0), _solve("casadi", 1, 400.0), _solve("casadi", 2, 50.0),
            _solve("casadi@legacy", 0, 1400.0), _solve("casadi@legacy", 1, 2000.0)]
    rows = _rows(runs)
    speed = rows["speedup over legacy"]
    assert speed["measured"] == 6.0  # median of 7 and 5; seed 2 has no legacy run
    assert speed["met"] is True
    steady = rows["biped steady-state time"]
    assert steady["measured"] == 200.0 and steady["met"] is True  # median of 200, 400, 50
    success = rows["success not lower than legacy"]
    assert success["met"] is True and "2/2 against 2/2" in success["distance"]


def test_a_seed_only_today_solves_counts_for_success_not_for_the_speedup() -> None:
    runs = [_solve("casadi", 0, 300.0), _solve("casadi", 1, 300.0),
            _solve("casadi@legacy", 0, 1200.0), _solve("casadi@legacy", 1, 3600.0, False)]
    rows = _rows(runs)
    assert rows["speedup over legacy"]["measured"] == 4.0
    assert rows["speedup over legacy"]["met"] is False
    assert rows["biped steady-state time"]["met"] is False
    assert "2/2 against 1/2" in rows["success not lower than legacy"]["distance"]
    runs[1]["success"] = False
    runs[3]["success"] = True
    assert rows != _rows(runs)
    worse = _rows(runs)["success not lower than legacy"]
    assert worse["met"] is False and "1/2 against 2/2" in worse["distance"]


def test_the_committed_benchmark_page_is_what_its_run_and_the_summary_render(
        tmp_path: Path) -> None:
    """docs/benchmarks.md is generated: rendered again from the run its header names, with
    today's bench/cases.yaml targets and bench/summary.md, it is byte for byte the page
    (a hand edit, or a target dropped from cases.yaml but not from the page, fails)."""
    page = ROOT / "docs" / "benchmarks.md"
    header = page.read_text().splitlines()[2]
    run = header.split("from `")[1].split("`")[0]
    out = tmp_path / "benchmarks.md"
    assert report.main([str(ROOT / run), "--out", str(out)]) == 0
    assert out.read_text() == page.read_text()
