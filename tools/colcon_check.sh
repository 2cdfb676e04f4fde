#!/usr/bin/env bash
# `make colcon-check`: prove the README's colcon route here, not only describe it.
#  1. colcon from PyPI (pins in tools/colcon-requirements.txt) into the project venv;
#  2. a clean copy of this tree (the files git knows or would add: no .venv, build, results);
#  3. `colcon build` there against the venv's ROS 2 (the venv prefix is the underlay; the
#     wheels' /opt/python CMake paths were rewritten once by tools/fix_wheel_cmake.py in
#     tools/setup.sh, which `make` runs first);
#  4. source the install space and run one short sweep with `ros2 run experiment_manager
#     sweep` from it, checking that the packages and the executable came from the install
#     space and that the sweep wrote its results row.
# The copy is removed afterwards unless KEEP=1 (it is always kept when a step fails).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
say() { printf '[colcon-check] %s\n' "$*"; }
die() { printf '[colcon-check] error: %s\n' "$*" >&2; exit 1; }

[ -x "$VENV/bin/python3" ] || die "no venv at $VENV: run 'make setup' first"
# shellcheck disable=SC1091
source "$VENV/bin/activate"
unset PYTHONPATH  # only the venv and, later, the install space

# 1. colcon, pinned (pip is quick when every pin is already installed).
say "installing colcon (tools/colcon-requirements.txt)"
python -m pip install -q --disable-pip-version-check -r "$ROOT/tools/colcon-requirements.txt"
command -v colcon >/dev/null || die "colcon not on PATH after installing it"

# 2. A clean copy.
WORK="$(mktemp -d "${TMPDIR:-/tmp}/poi-colcon-check.XXXXXX")"
WS="$WORK/ws"
mkdir -p "$WS"
ok=0
cleanup() {
  if [ "$ok" = 1 ] && [ "${KEEP:-0}" != 1 ]; then rm -rf "$WORK"; else say "left for inspection: $WORK"; fi
}
trap cleanup EXIT
(cd "$ROOT" && git ls-files -z --cached --others --exclude-standard) \
  | (cd "$ROOT" && while IFS= read -r -d '' f; do if [ -e "$f" ]; then printf '%s\0' "$f"; fi; done) \
  | (cd "$ROOT" && xargs -0 cp --parents -t "$WS")
[ -f "$WS/msg/package.xml" ] && [ ! -e "$WS/.venv" ] && [ ! -e "$WS/build" ] || die "the copy in $WS is not a clean tree"
say "clean copy of the tree: $WS ($(find "$WS" -type f | wc -l) files)"

# 3. colcon build: poi_interfaces (ament_cmake + rosidl) and the six ament_python packages.
say "colcon build (log: $WORK/colcon-build.log)"
start=$SECONDS
(cd "$WS" && colcon build --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python3" -DBUILD_TESTING=OFF) \
  >"$WORK/colcon-build.log" 2>&1 || { tail -40 "$WORK/colcon-build.log" >&2; die "colcon build failed"; }
grep -E '^Summary:' "$WORK/colcon-build.log" | sed 's/^/[colcon-check] /'
say "built in $((SECONDS - start)) s"
for pkg in poi_interfaces poi_chain swarm_controller arena_sim epuck_agent experiment_manager ros2_adapter; do
  [ -d "$WS/install/$pkg" ] || die "colcon did not install $pkg"
done

# 4. The install space, then one short sweep through `ros2 run`.
(
  set +u  # colcon's setup scripts read unset variables
  # shellcheck disable=SC1091
  source "$WS/install/setup.bash"
  set -u
  export ROS_DOMAIN_ID="${COLCON_CHECK_DOMAIN:-90}" ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  export ROS_LOG_DIR="$WORK/ros-log"
  # The wheels' bootstrapper re-executes python with LD_LIBRARY_PATH built from a set (its order
  # changes from process to process), and the venv's lib/ also holds the poi_interfaces that
  # tools/setup.sh built: put the install space's libraries first once, and tell the
  # bootstrapper (its own guard variable) that the path is final, so every node process loads
  # the typesupport libraries colcon built.
  LD_LIBRARY_PATH="$(python - "$WS/install" <<'PY'
import os, sys
parts = [p for p in os.environ.get("LD_LIBRARY_PATH", "").split(os.pathsep) if p]
ours = [p for p in parts if p.startswith(sys.argv[1] + "/")]
print(os.pathsep.join(dict.fromkeys(ours + [p for p in parts if p not in ours])))
PY
)"
  export LD_LIBRARY_PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  python - "$WS/install" <<'PY'
import sys
install = sys.argv[1]
import experiment_manager, poi_chain, epuck_agent, arena_sim, swarm_controller, poi_interfaces, ros2_adapter
from ros2_adapter.run import resolve
for mod in (experiment_manager, poi_chain, epuck_agent, arena_sim, swarm_controller, poi_interfaces, ros2_adapter):
    if not mod.__file__.startswith(install + "/"):
        sys.exit(f"[colcon-check] error: {mod.__name__} imported from {mod.__file__}, not from the install space")
kind, target = resolve("experiment_manager", "sweep")
if kind != "path" or not target.startswith(install + "/experiment_manager/lib/experiment_manager/"):
    sys.exit(f"[colcon-check] error: ros2 run would start {target}, not the install space's sweep")
print(f"[colcon-check] packages and 'ros2 run experiment_manager sweep' resolve to {install}")
PY
  out="$WORK/sweep"
  say "ros2 run experiment_manager sweep (3 robots, classical, max-time 30 s)"
  timeout -k 5 150 ros2 run experiment_manager sweep --robots 3 --approach classical --rule dc \
    --difficulty 0.52 --repetitions 1 --max-time 30 --jobs 1 --no-record --out "$out" \
    >"$WORK/sweep.log" 2>&1 || { cat "$WORK/sweep.log" >&2; die "the sweep failed"; }
  python - "$out/results.csv" <<'PY'
import csv, sys
with open(sys.argv[1], newline="") as fh:
    rows = list(csv.DictReader(fh))
if len(rows) != 1 or not rows[0].get("run_id", "").startswith("classical-dc-d0.52-"):
    sys.exit(f"[colcon-check] error: expected one classical results row in {sys.argv[1]}, got {rows!r}")
print(f"[colcon-check] results row: {rows[0]['run_id']} end_reason={rows[0].get('end_reason')} "
      f"sim_time_s={rows[0].get('sim_time_s')}")
PY
)
ok=1
say "ok: colcon build + ros2 run from the install space"
