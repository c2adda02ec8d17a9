#!/usr/bin/env bash
# Make this checkout ready: a project-local venv with ROS 2 Jazzy (PyPI wheels), the solver
# stack, the traj_gen_msgs interfaces (and tf2_msgs where it is missing) built by rosidl, and
# traj_gen itself (editable).
# Idempotent: each step is skipped when the inputs it depends on have not changed.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="$root/.venv"
stamps="$venv/.stamps"
python_bin=${PYTHON:-python3.11}
command -v "$python_bin" >/dev/null || python_bin=python3

say() { printf '[bootstrap] %s\n' "$*"; }
digest() { cat "$@" | sha256sum | cut -c1-16; }
fresh() { [ -f "$stamps/$1" ] && [ "$(cat "$stamps/$1")" = "$2" ]; }
stamp() { mkdir -p "$stamps" && echo "$2" > "$stamps/$1"; }

start=$(date +%s)

if [ ! -x "$venv/bin/python" ]; then
  say "creating $venv with $($python_bin --version)"
  "$python_bin" -m venv "$venv"
fi
py="$venv/bin/python"
export VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH"

# 1. Python packages, pinned (requirements.txt) with pinned transitive versions (constraints.txt).
key=$(digest "$root/requirements.txt" "$root/constraints.txt")
if ! fresh pip "$key"; then
  say "installing Python packages (pinned)"
  "$py" -m pip install -q --disable-pip-version-check pip==26.3 setuptools==80.9.0 wheel==0.45.1
  # Byte-compiling takes 41 of this step's 80 s, but keep it: where PYTHONDONTWRITEBYTECODE
  # is set (this machine) nothing compiles later, and without .pyc every test process pays
  # for its imports again (2026-12-16: a fresh clone installed with --no-compile ran pytest
  # in 924 s; the same suite with compiled packages took 695 s).
  "$py" -m pip install -q --disable-pip-version-check -r "$root/requirements.txt" -c "$root/constraints.txt"
  stamp pip "$key"
  rm -f "$stamps/traj_gen_msgs" "$stamps/tf2_msgs" "$stamps/msgs"  # a new ROS wheel set: rebuild the interfaces
fi

# 2. Mend the ROS wheels' exported CMake targets, which name the wheel builder's include paths.
py_include=$("$py" -c 'import sysconfig; print(sysconfig.get_path("include"))')
np_include=$("$py" -c 'import numpy; print(numpy.get_include())')
broken=$(grep -l "/opt/python/cp311-cp311" "$venv"/share/*/cmake/*.cmake 2>/dev/null || true)
if [ -n "$broken" ]; then
  say "mending include paths in $(echo "$broken" | wc -l) CMake export files"
  # shellcheck disable=SC2086
  sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_include#g" \
         -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g" $broken
fi

# 3. Interface packages, built with rosidl and installed into the venv prefix (their Python
#    packages land in site-packages, their typesupport libraries in .venv/lib, which the wheels'
#    bootstrapper already puts on the library path). The same CMake packages that the colcon
#    build of the root CMakeLists.txt adds as subprojects, built here one by one.
build_interfaces() {  # name, source folder; skipped while its inputs are unchanged
  local name=$1 src=$2 key build
  key=$(digest "$src/CMakeLists.txt" "$src/package.xml" "$src"/*/*)
  if fresh "$name" "$key" && "$py" -c "import $name.msg" 2>/dev/null; then
    return
  fi
  say "building $name (rosidl + cmake)"
  build="$root/build/$name"
  rm -rf "$build" && mkdir -p "$root/build"
  AMENT_PREFIX_PATH="$venv" CMAKE_PREFIX_PATH="$venv" \
    cmake -S "$src" -B "$build" -DCMAKE_INSTALL_PREFIX="$venv" -DBUILD_TESTING=OFF \
          -DPython3_EXECUTABLE="$py" -DCMAKE_BUILD_TYPE=Release > "$build.log" 2>&1 \
    || { cat "$build.log"; exit 1; }
  cmake --build "$build" -j2 >> "$build.log" 2>&1 || { tail -50 "$build.log"; exit 1; }
  cmake --install "$build" >> "$build.log" 2>&1 || { tail -50 "$build.log"; exit 1; }
  stamp "$name" "$key"
}
# The two packages are independent: built side by side (one's cmake configure runs while the
# other compiles), each failure still stops the bootstrap.
build_interfaces traj_gen_msgs "$root/msg_defs" &
msgs_job=$!
# tf2_msgs (for /tf) is not among the PyPI wheels: upstream's messages, built only where no
# tf2_msgs is installed; one built from third_party/ (its package.xml says so) is kept fresh.
if ! "$py" -c 'import tf2_msgs.msg' 2>/dev/null \
   || grep -qs "built by traj_gen" "$venv/share/tf2_msgs/package.xml"; then
  build_interfaces tf2_msgs "$root/third_party/tf2_msgs"
fi
wait "$msgs_job"

# 4. traj_gen itself, editable, with its console entry points.
key=$(digest "$root/setup.py" "$root/setup.cfg" "$root/package.xml")
if ! fresh pkg "$key"; then
  say "installing traj_gen (editable)"
  "$py" -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e "$root"
  stamp pkg "$key"
fi

say "ready in $(( $(date +%s) - start )) s (activate with: . .venv/bin/activate)"
