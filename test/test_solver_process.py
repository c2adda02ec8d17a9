"""The solver child (planning/solver_process.py) as a caller that knows nothing of it meets it:
started with one BLAS thread although the caller set none, and gone soon after its caller is
killed outright, the fork server it came from with it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from traj_gen.planning.solver_process import SINGLE_THREAD_ENV

ROOT = Path(__file__).resolve().parents[1]

# A caller with no thread settings: it starts a solve long enough to be killed in the middle
# (a monopod hop from a random seed, N = 30), says the child's pid and waits.
CALLER = textwrap.dedent("""
    import time
    from traj_gen.planning.solver_process import SolverChild
    from traj_gen.request import PlanRequest
    if __name__ == "__main__":
        child = SolverChild(PlanRequest(robot="monopod", task="monopod-hop", nodes=30,
                                        seeds=[0], max_seed_attempts=1, backend="casadi"))
        print(child.pid, flush=True)
        time.sleep(600)
""")


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(item.decode().split("=", 1) for item in raw if b"=" in item)


def _parent_of(pid: int) -> int:
    return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])


def _gone(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state == "Z"


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="reads /proc (Linux)")
def test_a_child_has_one_blas_thread_and_ends_when_its_caller_is_killed() -> None:
    env = {k: v for k, v in os.environ.items() if k not in SINGLE_THREAD_ENV}
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    caller = subprocess.Popen([sys.executable, "-c", CALLER], env=env, text=True,
                              stdout=subprocess.PIPE)
    try:
        child = int(caller.stdout.readline())
        server = _parent_of(child)
        assert server != caller.pid  # forked by the fork server, not by the caller
        child_env = _environ(child)
        assert {k: child_env.get(k) for k in SINGLE_THREAD_ENV} == SINGLE_THREAD_ENV
        assert not set(SINGLE_THREAD_ENV) & set(_environ(caller.pid))
        time.sleep(1.0)
        assert not _gone(child)  # still solving
        caller.send_signal(signal.SIGKILL)
        caller.wait(5)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 5 and not (_gone(child) and _gone(server)):
            time.sleep(0.1)
        assert _gone(child), "the solver child outlived its killed caller by 5 s"
        assert _gone(server), "the fork server outlived its killed caller by 5 s"
    finally:
        caller.kill()
        caller.wait()
