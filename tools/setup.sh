#!/usr/bin/env bash
# One command from a fresh Debian machine to a working PoI Swarm venv:
# Debian build tools, .venv with the pinned wheels (ROS 2 Jazzy included), the poi_interfaces
# build, the six ament_python packages, and an activate script that sets the ROS environment.
# Every step is skipped when its inputs have not changed, so a second run takes seconds.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
PYTHON="${PYTHON:-python3.11}"
STAMPS="$VENV/.poi-stamps"
PACKAGES=(poi_chain swarm_controller arena_sim epuck_agent experiment_manager ros2_adapter)

say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] error: %s\n' "$*" >&2; exit 1; }
digest() { (cd "$ROOT" && find "$@" -type f ! -name '*.pyc' ! -path '*/__pycache__/*' ! -path '*.egg-info*' ! -path '*/artifacts/*' ! -path '*/build/*' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16); }
stamp_ok() { [ -f "$STAMPS/$1" ] && [ "$(cat "$STAMPS/$1")" = "$2" ]; }
stamp_set() { mkdir -p "$STAMPS"; printf '%s' "$2" > "$STAMPS/$1"; }

# 1. Debian tools the interface build needs.
missing=()
for tool in cmake g++ make; do command -v "$tool" >/dev/null 2>&1 || missing+=("$tool"); done
if [ ${#missing[@]} -gt 0 ]; then
  [ "$(id -u)" = 0 ] || die "missing ${missing[*]}; install them (sudo apt-get install cmake g++ make) and re-run"
  say "installing Debian packages: ${missing[*]}"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq cmake g++ make >/dev/null
fi

# 1b. Headless Chromium and its driver for the dashboard's browser test (Debian's packages).
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
  [ "$(id -u)" = 0 ] || die "missing chromium/chromedriver for the browser test; install them (sudo apt-get install chromium chromium-driver) and re-run"
  say "installing Debian packages: chromium chromium-driver"
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
fi

# 2. A Python for which the ros-jazzy-* wheels exist.
if [ ! -x "$VENV/bin/python3" ]; then
  command -v "$PYTHON" >/dev/null 2>&1 || die "$PYTHON not found: the ros-jazzy-* wheels exist only for CPython 3.11 (set PYTHON=/path/to/python3.11)"
  ver=$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  [ "$ver" = "3.11" ] || die "$PYTHON is Python $ver; the ros-jazzy-* wheels exist only for CPython 3.11 (set PYTHON=/path/to/python3.11)"
  say "creating $VENV with $PYTHON"
  "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python3"

# 3. Pinned wheels.
lock=$(digest requirements.lock)
if ! stamp_ok lock "$lock"; then
  say "installing pinned packages (requirements.lock)"
  "$PY" -m pip install -q --upgrade pip
  "$PY" -m pip install -q -r "$ROOT/requirements.lock"
  "$PY" tools/fix_wheel_cmake.py >/dev/null
  stamp_set lock "$lock"
  rm -f "$STAMPS/msg" "$STAMPS/packages"
fi

export VIRTUAL_ENV="$VENV" AMENT_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH"

# 4. The interface package, built with plain cmake into the venv prefix.
msgd=$(digest msg)
if ! stamp_ok msg "$msgd"; then
  say "building poi_interfaces (msg/)"
  rm -rf "$ROOT/build/msg" && mkdir -p "$ROOT/build"
  cmake -S "$ROOT/msg" -B "$ROOT/build/msg" -DCMAKE_PREFIX_PATH="$VENV" \
    -DPython3_EXECUTABLE="$PY" -DBUILD_TESTING=OFF >"$ROOT/build/msg-configure.log" 2>&1 \
    || die "configuring msg/ failed: see build/msg-configure.log"
  cmake --build "$ROOT/build/msg" -j"$(nproc)" >"$ROOT/build/msg-build.log" 2>&1 \
    || die "building msg/ failed: see build/msg-build.log"
  cmake --install "$ROOT/build/msg" --prefix "$VENV" >/dev/null
  stamp_set msg "$msgd"
fi

# 5. The six ament_python packages (a real install, so ament_index finds them like colcon's).
pkgd=$(digest src)
if ! stamp_ok packages "$pkgd"; then
  say "installing ${PACKAGES[*]}"
  args=()
  # setuptools never empties build/lib: a moved or deleted module would still be installed
  for p in "${PACKAGES[@]}"; do rm -rf "$ROOT/src/$p/build"; args+=("$ROOT/src/$p"); done
  "$PY" -m pip install -q --no-deps --no-build-isolation --force-reinstall "${args[@]}" 2>&1 \
    | grep -vE 'InformationOnly|warnings.warn|^\s*$|SetuptoolsDeprecationWarning|\*{8}|easy_install|setup.py install|standards-based|pypa/setuptools|See https' || true
  for p in "${PACKAGES[@]}"; do "$PY" -c "import $p" || die "package $p did not install"; done
  stamp_set packages "$pkgd"
fi

# 6. 'source .venv/bin/activate' is all a new shell needs.
if ! grep -q 'poi-swarm ROS environment' "$VENV/bin/activate"; then
  cat >>"$VENV/bin/activate" <<'ACT'
# --- poi-swarm ROS environment (added by tools/setup.sh) ---
export AMENT_PREFIX_PATH="$VIRTUAL_ENV"
export ROS_DISTRO=jazzy ROS_VERSION=2 ROS_PYTHON_VERSION=3
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_LOG_DIR="${ROS_LOG_DIR:-$(dirname "$VIRTUAL_ENV")/.ros/log}"
# --- end poi-swarm ---
ACT
fi
say "ready: source .venv/bin/activate"
