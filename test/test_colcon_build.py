"""A standard ROS 2 workspace: this repository in ws/src/, `colcon build`, `. install/setup.sh`.

What a new ROS user does (docs/ros.md, "Building with colcon"), end to end: colcon from PyPI
(pinned in test/colcon-requirements.txt, in a throwaway venv: colcon is the workspace's build
tool, not a dependency of traj_gen), a copy of the repository in a temporary workspace, one
`colcon build`, and then, in a fresh process that only sourced install/setup.sh, the
interfaces and the planner node's module imported from that workspace's install/.

The build is the one slow step of this test (rosidl generates and compiles the C, C++ and
Python code of traj_gen_msgs; tf2_msgs comes from the venv, where scripts/bootstrap.sh put
it). The colcon venv is kept under build/ between runs (keyed by the pins), the workspace is
not.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
VENV = Path(sys.prefix)  # the project venv: ROS 2 Jazzy wheels, rosidl, cmake modules
PINS = ROOT / "test" / "colcon-requirements.txt"
# What the package needs to build and install (the rest of the checkout is not part of it).
SOURCES = ("package.xml", "CMakeLists.txt", "setup.py", "setup.cfg", "resource", "traj_gen",
           "msg_defs", "third_party", "config", "launch")

if sys.prefix == sys.base_prefix:
    pytest.skip("needs the project venv (make setup)", allow_module_level=True)
if shutil.which("cmake") is None:
    pytest.skip("cmake is needed to build the interfaces", allow_module_level=True)
pytest.importorskip("rclpy", reason="rclpy is installed by scripts/bootstrap.sh")


def colcon_venv() -> Path:
    """colcon from PyPI in a venv of its own, created once per set of pins."""
    key = hashlib.sha256(PINS.read_bytes()).hexdigest()[:12]
    venv = ROOT / "build" / f"colcon-venv-{key}"
    colcon = venv / "bin" / "colcon"
    if not colcon.exists():
        shutil.rmtree(venv, ignore_errors=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        done = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "-q",
                               "--disable-pip-version-check", "-r", str(PINS)],
                              capture_output=True, text=True)
        if done.returncode != 0:
            shutil.rmtree(venv, ignore_errors=True)
            pytest.fail(f"installing colcon from {PINS.name} failed:\n{done.stderr[-3000:]}")
    return colcon


def copy_repository(src: Path) -> None:
    src.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)


def build_env() -> dict[str, str]:
    """The shell of a user who activated the venv: its python and cmake modules first."""
    inherited = ("PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH")
    env = {k: v for k, v in os.environ.items() if k not in inherited}
    env.update(VIRTUAL_ENV=str(VENV), PATH=f"{VENV / 'bin'}:{env.get('PATH', '/usr/bin:/bin')}",
               AMENT_PREFIX_PATH=str(VENV), CMAKE_PREFIX_PATH=str(VENV))
    return env


IMPORTS = """
import sys
import traj_gen_msgs.action, traj_gen_msgs.msg, traj_gen_msgs.srv
import traj_gen.ros.planner_node as node
from ament_index_python.packages import get_package_share_directory
from rclpy.serialization import deserialize_message, serialize_message
from traj_gen_msgs.msg import SolveStats
stats = SolveStats(seed=3, backend="casadi")
assert deserialize_message(serialize_message(stats), SolveStats) == stats  # typesupport loads
print(traj_gen_msgs.__file__)
print(node.__file__)
print(get_package_share_directory("traj_gen"))
print(get_package_share_directory("traj_gen_msgs"))
"""


def test_colcon_builds_the_workspace_and_install_is_importable(tmp_path):
    colcon = colcon_venv()
    ws = tmp_path / "ws"
    copy_repository(ws / "src" / "traj_gen")
    env = build_env()

    listed = subprocess.run([str(colcon), "list"], cwd=ws, env=env, capture_output=True,
                            text=True, check=True).stdout
    assert listed.split() == ["traj_gen", "src/traj_gen", "(ros.ament_cmake)"], listed

    start = time.monotonic()
    built = subprocess.run([str(colcon), "build", "--cmake-args", "-DBUILD_TESTING=OFF"],
                           cwd=ws, env=env, capture_output=True, text=True)
    seconds = time.monotonic() - start
    logs = ws / "log" / "latest_build" / "traj_gen" / "stdout_stderr.log"
    assert built.returncode == 0, (built.stdout[-2000:] + built.stderr[-2000:]
                                   + (logs.read_text()[-4000:] if logs.exists() else ""))
    print(f"colcon build: {seconds:.1f} s")
    install = ws / "install"
    assert (install / "traj_gen" / "lib" / "traj_gen" / "planner_node").exists()

    # A fresh process with nothing but what install/setup.sh sets (and the venv's python).
    clean = {k: v for k, v in build_env().items() if k not in ("AMENT_PREFIX_PATH",
                                                              "CMAKE_PREFIX_PATH")}
    shell = f'. "{install}/setup.sh" && exec "{VENV}/bin/python" -c "$0"'
    done = subprocess.run(["bash", "-c", shell, IMPORTS], env=clean, capture_output=True,
                          text=True, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    msgs_file, node_file, share, msgs_share = done.stdout.split()
    prefix = install / "traj_gen"
    for path in (msgs_file, node_file, share, msgs_share):
        assert Path(path).is_relative_to(prefix), path  # not the venv's, not the checkout's
