#!/usr/bin/env bash
# Build and install the ament interface packages msg_schemas/ (sap_leg_interfaces) and msg_schemas/tf2_msgs/
# (ROS 2 Jazzy's tf2_msgs, TFMessage only: no wheel of it on PyPI) into .venv with cmake + ninja, from the
# PyPI ROS 2 Jazzy wheels (DESIGN.md section 7). Called by scripts/setup.sh.
#   1. point the wheels' exported CMake files at this venv (they name the wheel builder's Python paths),
#   2. configure with CMAKE_PREFIX_PATH / AMENT_PREFIX_PATH = the venv, install prefix = the venv,
#   3. build and install; the generated Python package then imports with no extra environment.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
venv="$root/.venv"
py="$venv/bin/python"

cmake_bin=$(command -v cmake || true)
if [ -z "$cmake_bin" ]; then
  echo "cmake not found: install it (Debian: apt-get install cmake) and run scripts/setup.sh again" >&2
  exit 1
fi
for tool in cc c++; do
  command -v "$tool" > /dev/null || { echo "$tool not found: a C/C++ compiler is needed (Debian: apt-get install build-essential)" >&2; exit 1; }
done

site=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
py_include=$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
if [ ! -f "$py_include/Python.h" ]; then
  echo "Python.h not found in $py_include: the Python development headers are needed" >&2
  exit 1
fi

# 1. the wheels were built under /opt/python/cp311-cp311: rewrite those paths to this venv's
# (idempotent: a second run finds nothing left to rewrite)
{ grep -rl --include='*.cmake' '/opt/python/cp311-cp311' "$venv/share" "$venv/lib" 2>/dev/null || true; } | while read -r file; do
  sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g" \
         -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages#$site#g" "$file"
done

# 2. configure
export AMENT_PREFIX_PATH="$venv"
export CMAKE_PREFIX_PATH="$venv"
export PATH="$venv/bin:$PATH"
build_package() {  # source dir, build dir
  rm -rf "$2"
  "$cmake_bin" -S "$1" -B "$2" -G Ninja \
    -DCMAKE_MAKE_PROGRAM="$venv/bin/ninja" \
    -DCMAKE_INSTALL_PREFIX="$venv" \
    -DCMAKE_BUILD_TYPE=Release \
    -DBUILD_TESTING=OFF \
    -DPython3_EXECUTABLE="$py" \
    -DPython3_FIND_VIRTUALENV=ONLY
  # 3. build and install
  "$cmake_bin" --build "$2"
  "$cmake_bin" --install "$2"
}
build_package "$root/msg_schemas" "$root/build/sap_leg_interfaces"
build_package "$root/msg_schemas/tf2_msgs" "$root/build/tf2_msgs"
"$py" -c 'from sap_leg_interfaces.msg import Reference; print("sap_leg_interfaces installed:", Reference.__module__)'
"$py" -c 'from tf2_msgs.msg import TFMessage; print("tf2_msgs installed:", TFMessage.__module__)'
