"""Where a sampled benchmark run spent its time: py-spy's folded stacks, summarised.

bench/run.py runs the profiled job under ``py-spy record --native --format raw``. py-spy
samples from outside the process, so it sees the native frames inside CasADi, Ipopt, MUMPS
and BLAS that cProfile cannot (cProfile shows the whole solve as one nlpsol call), and it
adds little overhead, so a sampled seed still counts as a normal run.

A line of the raw (folded) format is ``outer;...;leaf COUNT``; a frame is
``function (file.py:line)`` for Python or ``function (library.so)`` for native code.
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path
from typing import Any

FRAME = re.compile(r"^(?P<func>.*?) \((?P<where>[^()]*)\)$")
PY_WHERE = re.compile(r"(\.py|<string>):\d+$")

# Which part of the stack a leaf frame belongs to (first match wins), so the split reads as
# "linear algebra vs evaluation vs our Python" whatever the library versions are called.
CATEGORIES: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("MUMPS (sparse LDL^T factor/solve)", re.compile(r"mumps", re.I)),
    ("BLAS/LAPACK (dense kernels)", re.compile(r"openblas|blas|lapack", re.I)),
    ("METIS (ordering)", re.compile(r"metis", re.I)),
    ("Ipopt (algorithm)", re.compile(r"ipopt", re.I)),
    ("CasADi (function/derivative evaluation)", re.compile(r"casadi", re.I)),
    ("Python (traj_gen, Pyomo, SymPy, ...)", PY_WHERE),
    ("libc/libm/other native", re.compile(r".")),
)


def _frames(stack: str) -> list[tuple[str, str]]:
    out = []
    for raw in stack.split(";"):
        m = FRAME.match(raw.strip())
        out.append((m["func"], m["where"]) if m else (raw.strip(), ""))
    return out


def _short(where: str) -> str:
    where = re.sub(r"-[0-9a-f]{8}(?=\.so)", "", where)  # auditwheel hash suffixes
    return where.split("site-packages/", 1)[-1]


def categorize(where: str) -> str:
    for name, pattern in CATEGORIES:
        if pattern.search(where):
            return name
    return CATEGORIES[-1][0]


def summarize(path: str | Path, top: int = 20) -> dict[str, Any]:
    """Category split, top leaf (self) frames and top inclusive Python frames of a folded file."""
    leaf: Counter[tuple[str, str]] = Counter()
    inclusive: Counter[tuple[str, str]] = Counter()
    category: Counter[str] = Counter()
    total = 0
    for line in Path(path).read_text(errors="replace").splitlines():
        stack, _, count = line.rpartition(" ")
        if not stack or not count.isdigit():
            continue
        n = int(count)
        frames = _frames(stack)
        if not frames:
            continue
        total += n
        func, where = frames[-1]
        leaf[(func, _short(where))] += n
        category[categorize(where)] += n
        for f in {(fn, _short(w).rsplit(":", 1)[0]) for fn, w in frames if PY_WHERE.search(w)}:
            inclusive[f] += n  # Python frames only: "which of our calls holds the time"
    if total == 0:
        return {"samples": 0, "note": f"no samples in {path}"}

    def rows(counter: Counter[tuple[str, str]]) -> list[dict[str, Any]]:
        return [{"function": f, "where": w, "samples": n, "share": n / total}
                for (f, w), n in counter.most_common(top)]

    return {"samples": total,
            "categories": [{"category": c, "samples": n, "share": n / total}
                           for c, n in category.most_common()],
            "self": rows(leaf), "inclusive_python": rows(inclusive)}
