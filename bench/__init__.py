"""The benchmarks of traj_gen and the tools behind bench/findings.md (not part of the package).

Run every tool from the repository root as a module, e.g.::

    python -m bench.run --quick          # make bench-quick
    python -m bench.sweep --nodes 50 --seed 0
    python -m bench.probes.kkt_probe --robot biped --nodes 30

``-m`` puts the working directory first on ``sys.path``, so ``traj_gen`` and ``bench`` are
this checkout's: a run from a git worktree measures the worktree's code, not the checkout
the virtual environment was installed from. bench/run.py alone also runs as a script
(``python bench/run.py``) and says how.

- run.py, worker.py, benchmark_page.py: the harness (``make bench``), one process per job,
  and the page it writes (docs/benchmarks.md, with bench/summary.md);
- calibration.py: the host's speed on a fixed NLP, recorded with every run;
- samples.py: py-spy's folded stacks summarised;
- sweep.py: one plan with ladder overrides, the tool of most findings;
- benchmark_grid.py: the Dask grid on this machine and its projection to more workers;
- chapter4.py, chapter4_report.py: the Chapter 4 experiment at full size;
- probes/: single-purpose measurements (probes/README.md);
- settings/: ladder variants for ``--settings``; cases.yaml: the benchmark's cases;
- results/: committed records (a run's ``<date>-<commit>.json``/``.jsonl``; the findings'
  records as ``<date>-<what they measured>.jsonl``).
"""

from traj_gen.planning.solver_process import use_one_blas_thread

# Every tool here measures single-threaded solves, as the planner's solver processes run
# them: the thread settings go in before numpy or the solver's libraries are loaded.
use_one_blas_thread()
