"""The benchmark harness end to end: ``bench/run.py --quick`` into a temporary folder.

Checks the harness, not the package's speed: the JSON has the quick cases, sizes and
timings, at least one success, the stage split, the model-build timings and the py-spy
profile (with native frames),
and the markdown summary is written (labelled as a quick run). About a minute on 2 cores.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def test_bench_quick_writes_json_and_markdown(tmp_path: Path) -> None:
    out, docs = tmp_path / "results", tmp_path / "benchmarks.md"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}
    proc = subprocess.run([sys.executable, str(ROOT / "bench" / "run.py"), "--quick",
                           "--out-dir", str(out), "--docs", str(docs)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]

    [json_path] = [p for p in out.glob("*-quick.json")]
    result = json.loads(json_path.read_text())
    assert (out / f"{json_path.stem}.jsonl").is_file()  # the resumable log
    assert result["meta"]["mode"] == "quick" and result["meta"]["machine"]["nproc"] >= 1
    for when in ("reference_start", "reference_end"):  # the host's speed on a fixed NLP
        ref = result["meta"]["machine"][when]
        assert ref["status"] == "Solve_Succeeded" and 0 < ref["median_cpu_s"] < 60, ref
    quick = yaml.safe_load((ROOT / "bench" / "cases.yaml").read_text())["quick"]
    expected = {c["name"] for c in quick["cases"]}
    cases = result["summary"]["cases"]
    assert set(cases) == expected
    solves = [r for r in result["runs"] if r["kind"] == "solve" and not r.get("profile")]
    assert solves and all(r["problem_size"].get("variables", 0) > 0 for r in solves)
    assert any(r["success"] for r in solves)
    for per in cases.values():
        for s in per.values():
            assert s["problem_size"]["variables"] > 0
            assert s["stages"] and all(st["reached"] >= 1 for st in s["stages"])
    ok = next(r for r in solves if r["success"] and r["backend"] == "casadi")
    assert ok["final_objective"] is not None and ok["verification"]["passed"]
    assert ok["stages"][-1]["eps"] == quick["cases"][0]["request"]["final_eps"]
    assert all(st["eval_s"] is not None and st["solver_s"] is not None for st in ok["stages"])
    assert all(0.0 < st["linear_algebra_s"] <= st["solver_s"] for st in ok["stages"])
    builds = result["summary"]["build"]
    assert builds and all(b["casadi_ready_s"] and b["problem_size"]["variables"] > 0
                          for b in builds.values())
    assert result["summary"]["derive"]["monopod"]["fresh_load_s"] > 0
    native = result["summary"]["profile"]["native_profile"]
    assert native["samples"] > 0 and native["self"]
    parts = {c["category"] for c in native["categories"]}
    assert any(p.startswith("MUMPS") for p in parts)  # native frames, not only Python
    assert result["summary"]["ratios"]["cone_vs_pyramid"]
    text = docs.read_text()
    assert "QUICK RUN" in text and "## Targets" in text and "## Profile" in text
    for name in expected:
        assert f"### {name}" in text
