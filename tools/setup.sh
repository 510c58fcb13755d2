#!/usr/bin/env bash
# One-step setup of the ecolc development environment (idempotent).
#
#   1. checks the system tools (python3 >= 3.10, cmake, a C and a C++ compiler)
#   2. creates .venv and installs requirements.in pinned by requirements.lock
#   3. repairs the CMake files of the ROS 2 wheels, which name the wheel builder's
#      Python and numpy include folders (/opt/python/cp3XX-...) (docs/architecture.md)
#   4. colcon-builds ros2_ws over msg/ (ecolc_msgs) and src/ (the Python packages)
#   5. compiles the numba kernels into numba's on-disk cache (tools/warm_kernels.py)
#
# Each step leaves a stamp in .venv/.ecolc-stamps and is skipped when its inputs
# did not change, so a rerun with nothing changed takes a second or two.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
VENV="$ROOT/.venv"
STAMPS="$VENV/.ecolc-stamps"
PY=${PYTHON:-python3}

die() { echo "setup: $*" >&2; exit 1; }
say() { echo "setup: $*"; }

# --- 1. system tools -------------------------------------------------------
command -v "$PY" >/dev/null 2>&1 || die "python3 not found: install python3 (Debian/Ubuntu: apt install python3 python3-venv python3-dev)"
"$PY" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 10) else 1)' \
  || die "python3 >= 3.10 needed, found $("$PY" --version 2>&1): install a newer python3"
"$PY" -c 'import venv, ensurepip' 2>/dev/null || die "python3 venv module missing: install python3-venv"
command -v cmake >/dev/null 2>&1 || die "cmake not found: install cmake (apt install cmake)"
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || die "no C compiler: install gcc (apt install build-essential)"
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || die "no C++ compiler: install g++ (apt install build-essential)"
command -v make >/dev/null 2>&1 || die "make not found: install make (apt install make)"

# --- 2. virtual environment -----------------------------------------------
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  "$PY" -m venv "$VENV"
fi
mkdir -p "$STAMPS"
# One setup at a time (parallel `make test` and `make demo`, or several shells).
exec 9>"$STAMPS/lock"
flock 9
req_hash=$(cat requirements.in requirements.lock | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMPS/pip" 2>/dev/null)" != "$req_hash" ]; then
  say "installing pinned Python packages (first time: about a minute)"
  "$VENV/bin/python" -m pip install -q --upgrade pip 2>&1 | grep -v "^WARNING: Location" || true
  "$VENV/bin/python" -m pip install -q -r requirements.in -c requirements.lock 2>&1 \
    | grep -v "^WARNING: Location" || true
  "$VENV/bin/python" -c "import rclpy, libsumo, filterpy, mcap_ros2, colcon_core" \
    || die "pip install failed (see above)"
  rm -f "$STAMPS/cmake-repair"
  echo "$req_hash" > "$STAMPS/pip"
fi

# --- 3. repair the wheels' CMake paths --------------------------------------
if [ ! -f "$STAMPS/cmake-repair" ]; then
  "$VENV/bin/python" tools/repair_wheel_cmake.py "$VENV"
  touch "$STAMPS/cmake-repair"
  rm -f "$STAMPS/colcon"
fi

# --- 4. colcon build ----------------------------------------------------------
src_hash=$( { find msg src -type f \( -name '*.msg' -o -name 'CMakeLists.txt' -o -name 'package.xml' \
                 -o -name 'setup.py' -o -name 'setup.cfg' \) -print0 | sort -z | xargs -0 sha256sum; } \
           | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMPS/colcon" 2>/dev/null)" != "$src_hash" ] || [ ! -f ros2_ws/install/setup.sh ]; then
  say "colcon build of ros2_ws (msg/ + src/)"
  (
    mkdir -p ros2_ws/log && cd ros2_ws
    export PATH="$VENV/bin:$PATH"
    export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    "$VENV/bin/colcon" --log-base log build --base-paths ../msg ../src --symlink-install \
      --event-handlers console_cohesion- summary+ status- \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
      > log/last_build_output.txt 2>&1 \
      || { tail -40 log/last_build_output.txt; die "colcon build failed (full log: ros2_ws/log/last_build_output.txt)"; }
  )
  echo "$src_hash" > "$STAMPS/colcon"
fi
# --- 5. numba kernels -------------------------------------------------------
# compiled once here into numba's on-disk cache (src/*/__pycache__), so the vehicle-side
# processes load machine code instead of compiling while they run
say "compiling the numba kernels"
( . tools/env.sh && python tools/warm_kernels.py ) || die "kernel compilation failed"
say "ready (activate with: source tools/env.sh)"
