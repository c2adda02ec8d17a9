"""What an Ipopt (or POUNCE) log says: iterations, exit status and where the time went.

The NL-file backends read the solver's log file; the embedded Ipopt writes the same text to
its ``output_file`` when timing statistics are asked for (SolveOptions.timing_statistics).
The timing-statistics block needs ``print_timing_statistics yes`` and print_level >= 3.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

# The EXIT lines Ipopt (and POUNCE, which mirrors them) print, as Ipopt status names.
EXIT_LINES: list[tuple[str, str]] = [
    ("Optimal Solution Found", "Solve_Succeeded"),
    ("Solved To Acceptable Level", "Solved_To_Acceptable_Level"),
    ("Feasible point for square problem found", "Feasible_Point_Found"),
    ("Maximum Number of Iterations Exceeded", "Maximum_Iterations_Exceeded"),
    ("Maximum CPU time exceeded", "Maximum_CpuTime_Exceeded"),
    ("Maximum wallclock time exceeded", "Maximum_WallTime_Exceeded"),
    ("Maximum Wall Time Exceeded", "Maximum_WallTime_Exceeded"),
    ("Converged to a point of local infeasibility", "Infeasible_Problem_Detected"),
    ("Restoration Failed", "Restoration_Failed"),
    ("Search Direction is becoming Too Small", "Search_Direction_Becomes_Too_Small"),
    ("Iterates diverging", "Diverging_Iterates"),
    ("Problem has too few degrees of freedom", "Not_Enough_Degrees_Of_Freedom"),
    ("Stopping optimization at current point as requested by user", "User_Requested_Stop"),
    ("Invalid number in NLP function or derivative detected", "Invalid_Number_Detected"),
    ("Error in step computation", "Error_In_Step_Computation"),
]

_ITER_RE = re.compile(r"Number of Iterations\.*:\s*(\d+)")
_EXIT_RE = re.compile(r"EXIT:\s*(.+)")
_FUNC_TIME_RE = re.compile(r"Total seconds in NLP function evaluations\s*=\s*([0-9.eE+-]+)")
_TOTAL_RE = re.compile(r"Total seconds in (?:IPOPT|POUNCE)[^=]*=\s*([0-9.eE+-]+)")
_TIMING_RE = re.compile(r"^\s*([A-Za-z][A-Za-z ]*?)\.{2,}:\s*([0-9.eE+-]+)s?"
                        r"(?:\s*\(sys:\s*[0-9.eE+-]+\s*wall:\s*([0-9.eE+-]+)\))?", re.M)


@dataclass
class SolverLog:
    iterations: int | None = None
    raw_status: str | None = None  # an Ipopt status name (map_ipopt_status), or the EXIT text
    eval_time: float | None = None  # s in function/derivative evaluations
    total_time: float | None = None  # s the solver reports for itself (all attempts)
    attempts: int = 0  # POUNCE re-solves print one "Total seconds" line each
    linear_algebra_time: float | None = None  # s in KKT solves (timing statistics only)
    timing: dict[str, float] = field(default_factory=dict)  # every timing-statistics entry


def parse_solver_log(text: str) -> SolverLog:
    """Read a log written with print_level >= 3 (timing entries only if they were asked)."""
    out = SolverLog()
    it = _ITER_RE.findall(text)
    out.iterations = int(it[-1]) if it else None
    exits = _EXIT_RE.findall(text)
    if exits:
        line = exits[-1].strip()
        out.raw_status = next((name for key, name in EXIT_LINES if key.lower() in line.lower()),
                              line)
    totals = [float(x) for x in _TOTAL_RE.findall(text)]
    out.total_time = sum(totals) if totals else None
    out.attempts = len(totals)
    block = text[text.find("Timing Statistics"):] if "Timing Statistics" in text else ""
    for name, value, wall in _TIMING_RE.findall(block):
        out.timing[name.strip()] = float(wall or value)  # wall time when Ipopt prints it
    ft = _FUNC_TIME_RE.findall(text)
    eval_time = out.timing.get("TotalFunctionEvaluations",
                               out.timing.get("Function Evaluations"))
    out.eval_time = eval_time if eval_time is not None else (float(ft[-1]) if ft else None)
    # Ipopt: every KKT solve (factorization, back solves, inertia corrections) is inside
    # PDSystemSolverTotal; POUNCE reports the LinearSystem* parts only.
    la = out.timing.get("PDSystemSolverTotal")
    if la is None:
        parts = [out.timing[k] for k in ("LinearSystemSymbolicFactorization",
                                         "LinearSystemFactorization", "LinearSystemBackSolve")
                 if k in out.timing]
        la = sum(parts) if parts else None
    out.linear_algebra_time = la
    return out


_ITERATION_START = "*** Beginning Iteration"
_FACTORIZATIONS_RE = re.compile(r"Number of trial factorizations performed:\s*(\d+)")
# IpMumpsSolverInterface's IncreaseQuality, at print level >= 6. Ipopt raises MUMPS's pivot
# tolerance (pivtol -> sqrt(pivtol), up to mumps_pivtolmax) when a solve looks inaccurate and
# never lowers it again within the solve: more pivoting, more fill-in, slower factorizations.
_PIVTOL_RE = re.compile(r"Increasing pivot tolerance for MUMPS from\s*\S+\s*to\s*(\S+?)\.?$")


def factorizations_per_iteration(text: str) -> list[int]:
    """KKT factorizations of each iteration's step, from a journal written at print level
    >= 6 (Ipopt prints the count after each primal-dual solve; a second-order correction or
    a restoration step adds its own). Entry k is the step taken from iteration k."""
    counts: list[int] = []
    for line in text.splitlines():
        if line.startswith(_ITERATION_START):
            counts.append(0)
        elif counts:
            m = _FACTORIZATIONS_RE.match(line)
            if m:
                counts[-1] += int(m.group(1))
    return counts


def pivot_tolerance_per_iteration(text: str) -> list[float]:
    """MUMPS's pivot tolerance after each iteration's step, from the same journal as
    factorizations_per_iteration: NaN until Ipopt first raises it (its start value, the
    option mumps_pivtol, is not printed there)."""
    values: list[float] = []
    current = float("nan")
    for line in text.splitlines():
        if line.startswith(_ITERATION_START):
            values.append(current)
        else:
            m = _PIVTOL_RE.search(line.strip())
            if m:
                current = float(m.group(1))
                if values:
                    values[-1] = current
    return values
