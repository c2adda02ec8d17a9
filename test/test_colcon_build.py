"""A standard ROS 2 workspace, as docs/ros.md "Building with colcon" builds it, word for word.

The commands are read from that section of docs/ros.md (the code blocks of steps 1-4, in
order), so what is tested is what a new user types: a clone of this checkout in `ws/src/`,
`make -C src/traj_gen setup` in the clone (its own venv, inside the source tree), colcon from
PyPI in a venv of the workspace, `colcon list`, `colcon build`; then, in a new shell,
`. install/setup.bash` and `install/traj_gen/lib/traj_gen/planner_node`, which must answer a
`~/plan` request (a small monopod hop) from this test's rclpy client.

Only two things are replaced: `~/ws` (the docs' example) by a temporary folder, and
`<this repository>` by this checkout (git clones its committed HEAD: uncommitted changes are
not part of the test, and a warning says so). Of the lines of step 4 that start a node, the
two `ros2` ones need ros2cli, which the PyPI wheels lack; the last one is run (the same node).
The planner gets a temporary HOME, so its library (config/planner.yaml:
`~/.local/share/traj_gen/library`) is not the user's; TRAJ_GEN_CACHE keeps the user's cache of
derived equations of motion.

It takes minutes: step 2 builds the clone's venv, as on a fresh machine (most of it pip and
rosidl), and step 3 compiles the interfaces again.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "ros.md"
SECTION = "## Building with colcon"
EXAMPLE_WS = "~/ws"
REPOSITORY = "<this repository>"

if not (ROOT / ".git").exists():
    pytest.skip("needs a git checkout: the workspace gets a clone of it", allow_module_level=True)
for tool in ("git", "make", "cmake"):
    if shutil.which(tool) is None:
        pytest.skip(f"{tool} is needed by the documented steps", allow_module_level=True)
rclpy = pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")


def documented_steps() -> dict[int, list[str]]:
    """The commands of each numbered step of the section, in order (comments kept: bash
    ignores them), from its indented code blocks."""
    text = DOC.read_text()
    start = text.index(SECTION)
    end = text.index("\n#", start + len(SECTION))  # the next heading
    steps: dict[int, list[str]] = {}
    step = 0
    for line in text[start:end].splitlines():
        number = re.match(r"(\d+)\. ", line)
        if number:
            step = int(number.group(1))
        elif line and not line.startswith(" "):  # prose outside the numbered steps
            step = 0
        elif line.startswith(" " * 7) and line.strip() and step:
            steps.setdefault(step, []).append(line.strip())
    return steps


def fresh_env(**extra: str) -> dict[str, str]:
    """A new user's shell: nothing activated or sourced (this test's own venv, ROS paths and
    the pytest process's PYTHONPATH left out)."""
    # (_ROS_WHEELS_BOOTSTRAP_COMPLETE: set by the ROS wheels' bootstrapper of this test's
    # venv once it has put that venv's lib/ on LD_LIBRARY_PATH; inherited, it would stop the
    # clone's venv from doing the same for its own.)
    dropped = ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME", "AMENT_PREFIX_PATH",
               "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH", "LD_LIBRARY_PATH",
               "_ROS_WHEELS_BOOTSTRAP_COMPLETE")
    env = {k: v for k, v in os.environ.items()
           if k not in dropped and not k.startswith(("PYTEST_", "COLCON_"))}
    env["PATH"] = os.pathsep.join(p for p in env.get("PATH", "/usr/bin:/bin").split(os.pathsep)
                                  if not p.startswith(sys.prefix))
    env.update(extra)
    return env


def script(lines: list[str], ws: Path) -> str:
    """bash that echoes and runs each line, stopping at the first that fails."""
    out = ["set -e -o pipefail"]
    for line in lines:
        line = line.replace(EXAMPLE_WS, str(ws)).replace(REPOSITORY, str(ROOT))
        out += [f"printf '%s\\n' {shell_quote('$ ' + line)}", line]
    return "\n".join(out) + "\n"


def shell_quote(text: str) -> str:
    return "'" + text.replace("'", "'\"'\"'") + "'"


def plan_request():
    from traj_gen_msgs.srv import PlanTrajectory

    request = PlanTrajectory.Request()
    request.request.robot = "monopod"
    request.request.task = "monopod-hop"
    request.request.nodes = 10
    request.request.final_eps = 1e-2
    request.request.seeds = [0, 1]
    request.request.time_limit = 600.0
    return request


def ask_plan(planner: subprocess.Popen, log: Path, timeout: float):
    """~/plan of the planner started from install/, from a client node of this process."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from traj_gen_msgs.srv import PlanTrajectory

    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node("colcon_test_client", context=context)
    try:
        client = node.create_client(PlanTrajectory, "/planner/plan")
        deadline = time.monotonic() + 120.0
        while not client.wait_for_service(timeout_sec=1.0):
            assert planner.poll() is None, f"the planner ended:\n{log.read_text()[-4000:]}"
            assert time.monotonic() < deadline, f"no /planner/plan in 120 s:\n{log.read_text()}"
        future = client.call_async(plan_request())
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.spin_until_future_complete(future, timeout_sec=timeout)
        executor.shutdown()
        assert future.done(), f"no answer to ~/plan in {timeout:.0f} s"
        return future.result()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


PROBE = """
import traj_gen, traj_gen.ros.planner_node, traj_gen_msgs.srv
from ament_index_python.packages import get_package_share_directory
print(traj_gen.__file__)
print(traj_gen_msgs.srv.__file__)
print(get_package_share_directory("traj_gen"))
print(get_package_share_directory("traj_gen_msgs"))
"""


def test_documented_colcon_workflow_builds_and_the_installed_planner_answers(tmp_path):
    steps = documented_steps()
    assert sorted(steps) == [1, 2, 3, 4], steps
    assert any("colcon build" in line for line in steps[3]), steps[3]
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain",
                            "--untracked-files=no"], capture_output=True, text=True).stdout
    if dirty.strip():
        warnings.warn("uncommitted changes are not tested: the workspace clones HEAD",
                      stacklevel=1)
    ws = tmp_path / "ws"
    log = tmp_path / "steps-1-3.log"

    # Steps 1-3, one shell.
    start = time.monotonic()
    with open(log, "w") as out:
        done = subprocess.run(["bash", "-c", script(steps[1] + steps[2] + steps[3], ws)],
                              cwd=tmp_path, env=fresh_env(), stdout=out,
                              stderr=subprocess.STDOUT, text=True)
    seconds = time.monotonic() - start
    text = log.read_text()
    assert done.returncode == 0, f"steps 1-3 failed after {seconds:.0f} s:\n{text[-6000:]}"
    print(f"steps 1-3 (clone, make setup, colcon venv, list, build): {seconds:.0f} s")
    clone = ws / "src" / "traj_gen"
    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip()
    assert subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip() == head
    listed = text.split("$ colcon-venv/bin/colcon list", 1)[1].splitlines()[1]
    assert listed.split() == ["traj_gen", "src/traj_gen", "(ros.ament_cmake)"], listed
    install = ws / "install" / "traj_gen"
    assert (install / "lib" / "traj_gen" / "planner_node").exists()

    # Step 4, a new shell: the lines up to the node, then the node itself (it keeps running).
    *before, node_line = [line for line in steps[4] if not line.startswith(("ros2 ", "#"))]
    assert node_line.startswith("install/traj_gen/lib/traj_gen/planner_node"), node_line
    home = tmp_path / "home"
    home.mkdir()
    cache = os.environ.get("TRAJ_GEN_CACHE") or str(Path.home() / ".cache" / "traj_gen")
    env = fresh_env(HOME=str(home), TRAJ_GEN_CACHE=cache)
    node_log = tmp_path / "planner_node.log"
    with open(node_log, "w") as out:
        planner = subprocess.Popen(["bash", "-c", script(before, ws) + "exec " + node_line],
                                   cwd=ws, env=env, stdout=out, stderr=subprocess.STDOUT,
                                   text=True)
    try:
        start = time.monotonic()
        answer = ask_plan(planner, node_log, timeout=900.0)
        print(f"planner from install/: ~/plan answered in {time.monotonic() - start:.0f} s "
              f"(start included): {answer.message}")
        assert answer.success, answer.message + "\n" + node_log.read_text()[-3000:]
        assert answer.stats.verified
        library = home / ".local" / "share" / "traj_gen" / "library"
        assert Path(answer.mcap_path).parent == library and Path(answer.mcap_path).is_file()
        # The interfaces' Python extension modules the running node loaded are install/'s.
        # (Their C libraries may be install/'s or those of the venv's own build of the same
        # msg_defs/: the wheels' bootstrapper reorders LD_LIBRARY_PATH; docs/ros.md.)
        maps = Path(f"/proc/{planner.pid}/maps")
        if maps.exists():
            loaded = {Path(line.split()[-1]) for line in maps.read_text().splitlines()
                      if "traj_gen_msgs" in line and line.split()[-1].startswith("/")}
            modules = {p for p in loaded if p.parent.name == "traj_gen_msgs"}
            assert modules and all(p.is_relative_to(install) for p in modules), modules
            venv_lib = clone / ".venv" / "lib"
            assert all(p.is_relative_to(install) or p.parent == venv_lib for p in loaded), \
                loaded
    finally:
        planner.send_signal(signal.SIGINT)  # Ctrl-C
        try:
            planner.wait(timeout=30)
        except subprocess.TimeoutExpired:
            planner.kill()
            planner.wait()
    assert planner.returncode == 0, node_log.read_text()[-3000:]

    # And the Python side of install/ is what that shell imports (the node's own python).
    python = clone / ".venv" / "bin" / "python"
    shell = script(before, ws) + f'exec "{python}" -c "$0"'
    probe = subprocess.run(["bash", "-c", shell, PROBE], cwd=ws, env=env, capture_output=True,
                           text=True)
    assert probe.returncode == 0, probe.stderr[-3000:]
    for path in probe.stdout.split()[-4:]:
        assert Path(path).is_relative_to(install), path  # not the venv's, not the checkout's
    shutil.rmtree(ws, ignore_errors=True)  # 1.3 GB, most of it the clone's venv
