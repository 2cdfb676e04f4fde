#!/usr/bin/env bash
# build.sh PREFIX — build the thesis's published ARGoS code (classical approach) into PREFIX.
#
#   PREFIX/bin/argos3, PREFIX/lib/argos3/*.so   ARGoS 3.0.0-beta48 + demiurge e-puck v48
#   PREFIX/src/argos3, PREFIX/src/argos3-epuck   their sources
#   PREFIX/src/blockchain-swarm-robotics/build   thesis controller + loop functions (patched)
#
# Environment:
#   ARGOS3_URL, EPUCK_URL, THESIS_URL  clone sources (default: GitHub). Any git URL or local git
#                                      dir works, e.g. THESIS_URL=$HOME/src/blockchain-swarm-robotics
#   SRCDIR       where sources go (default PREFIX/src)
#   STEPS        subset of "deps fetch patch argos epuck thesis" (default: all of them)
#                e.g. STEPS="fetch patch thesis" against an ARGoS already installed in PREFIX
#   JOBS         make -j (default 2)
#   LISTEN_WHOLE=1  also build the "listen during the whole dissemination" ablation into
#                   .../blockchain-swarm-robotics/build_lt (controller line 717 patched)
#   FIXED_SEED=1    also build .../build_fixed where the loop functions' RNG, which Init() reseeds
#                   with std::clock() (CPU time), is seeded with the ARGoS random_seed instead, so
#                   a run is repeatable (the default build is as published: not repeatable)
#   TRACE=1      also build .../build_trace: build_fixed plus one "TRACE ..." line per robot and
#                tick on stdout (pose, state, opinions heard, quality, opinion), for `calibrate`
#   NO_APT=1     only check the build tools, never call apt-get
set -euo pipefail

PREFIX=${1:?usage: build.sh PREFIX}
mkdir -p "$PREFIX"; PREFIX=$(cd "$PREFIX" && pwd)
SRCDIR=${SRCDIR:-$PREFIX/src}
STEPS=" ${STEPS:-deps fetch patch argos epuck thesis} "
JOBS=${JOBS:-2}

# Pinned versions (the ones the reference data was produced with).
ARGOS3_URL=${ARGOS3_URL:-https://github.com/ilpincy/argos3.git}
ARGOS3_COMMIT=52c6b341bc4339c0fa2a5d12ee56be2d48794519   # tag 3.0.0-beta48
EPUCK_URL=${EPUCK_URL:-https://github.com/demiurge-project/argos3-epuck.git}
EPUCK_COMMIT=bf7af20e104e279e891aedf9eeea1f2271e726c5    # tag v48
THESIS_URL=${THESIS_URL:-https://github.com/PoI-Research/blockchain-swarm-robotics.git}
THESIS_COMMIT=91977f9476d67452aa32577fbe4b84c28a8ca838   # master HEAD, "Update README.md"

# Debian 12 packages that suffice (ARGoS is built without Qt/OpenGL, Lua and FreeImage).
APT_PACKAGES="build-essential cmake git pkg-config python3"

step() { [[ "$STEPS" == *" $1 "* ]]; }
log() { echo "[build.sh] $*"; }

if step deps; then
  missing=""
  for t in g++ make cmake git pkg-config python3; do command -v "$t" >/dev/null || missing="$missing $t"; done
  if [[ -n "$missing" ]]; then
    [[ -n "${NO_APT:-}" ]] && { echo "missing tools:$missing (apt packages: $APT_PACKAGES)" >&2; exit 1; }
    SUDO=""; [[ $(id -u) -ne 0 ]] && SUDO=sudo
    $SUDO apt-get update && $SUDO apt-get install -y --no-install-recommends $APT_PACKAGES
  fi
  log "tools: $(g++ --version | head -1); $(cmake --version | head -1)"
fi

# get URL COMMIT DIR SPARSE-PATHS...: checkout of COMMIT restricted to the paths we need
# (sparse, so local mirrors that lack an unrelated large blob still work).
get() {
  local url=$1 commit=$2 dir=$3; shift 3
  if [[ -d "$dir/.git" ]] && [[ "$(git -C "$dir" rev-parse HEAD 2>/dev/null)" == "$commit" ]]; then
    log "$dir already at $commit"; return
  fi
  rm -rf "$dir"
  git clone -q --no-checkout "$url" "$dir"
  git -C "$dir" sparse-checkout set --no-cone "$@"
  git -C "$dir" -c advice.detachedHead=false checkout -q --detach "$commit"
  [[ "$(git -C "$dir" rev-parse HEAD)" == "$commit" ]]
  log "$dir at $commit"
}

TH=$SRCDIR/blockchain-swarm-robotics
if step fetch; then
  mkdir -p "$SRCDIR"
  get "$ARGOS3_URL" "$ARGOS3_COMMIT" "$SRCDIR/argos3" '/*'
  # tech_report/ (a PDF) is not needed and is missing from some mirrors.
  get "$EPUCK_URL" "$EPUCK_COMMIT" "$SRCDIR/argos3-epuck" '/*' '!/tech_report/'
  get "$THESIS_URL" "$THESIS_COMMIT" "$TH" '/*'
fi

# Minimal patches to the thesis code (each must apply exactly; re-running is a no-op):
#  1. no Lua:    CMakeLists.txt  find_package(Lua REQUIRED) is commented out (unused by this code)
#  2. no Redis:  loop functions link without libredis++.a/libhiredis.a, drop the include and
#                `using namespace sw::redis`, and the two `Redis(redisURI).publish("experimentData",
#                outputString)` calls become `std::cout << "RESULT " << outputString` (same JSON).
if step patch; then
  python3 - "$TH" <<'PY'
import pathlib, sys
th = pathlib.Path(sys.argv[1])
lf = th / "loop_functions/environment_classification_loop_functions"
edits = [
    (th / "CMakeLists.txt", "\nfind_package(Lua REQUIRED)", "\n#find_package(Lua REQUIRED)", 1),
    (lf / "CMakeLists.txt", "\n  libredis++.a\n  libhiredis.a)", "\n)", 1),
    (lf / "environment_classification_loop_function.cpp",
     "#include <sw/redis++/redis++.h>\n", "\n", 1),
    (lf / "environment_classification_loop_function.cpp", "using namespace sw::redis;\n", "\n", 1),
    (lf / "environment_classification_loop_function.cpp",
     "auto redis = Redis(redisURI);\n            redis.publish(\"experimentData\", outputString);",
     "std::cout << \"RESULT \" << outputString << std::endl;", 2),
]
for path, old, new, count in edits:
    text = path.read_text()
    n = text.count(old)
    if n == 0 and new in text:
        continue                          # already patched
    if n != count:
        sys.exit(f"patch failed: {path}: expected {count} x {old!r}, found {n}")
    path.write_text(text.replace(old, new))
    print(f"[build.sh] patched {path.relative_to(th)} ({count}x)")
PY
  # variant NAME FILE OLD NEW: copy of the patched code with one more one-line edit
  variant() {
    local name=$1 file=$2 old=$3 new=$4
    rm -rf "$TH-$name"; mkdir -p "$TH-$name"
    cp -r "$TH/CMakeLists.txt" "$TH/cmake" "$TH/controllers" "$TH/loop_functions" "$TH-$name/"
    [[ $(grep -cF "$old" "$TH-$name/$file") == 1 ]] || { echo "$name patch failed" >&2; exit 1; }
    python3 -c 'import sys; p,o,n=sys.argv[1:]; t=open(p).read(); open(p,"w").write(t.replace(o,n))' \
        "$TH-$name/$file" "$old" "$new"
    log "variant $name prepared in $TH-$name"
  }
  [[ -n "${LISTEN_WHOLE:-}" ]] && variant lt \
      controllers/epuck_environment_classification/epuck_environment_classification.cpp \
      'if (m_sStateData.remainingDiffusingTime < 30)' 'if (true)'
  [[ -n "${FIXED_SEED:-}" ]] && variant fixed \
      loop_functions/environment_classification_loop_functions/environment_classification_loop_function.cpp \
      'm_pcRNG->SetSeed(std::clock());' 'm_pcRNG->SetSeed(CSimulator::GetInstance().GetRandomSeed());'
  if [[ -n "${TRACE:-}" ]]; then
    # The calibration trace (docs/fidelity.md, `calibrate`): the fixed-seed variant plus one line
    # per robot and tick from PreStep, before the controllers step: clock, id, x, y, yaw, state
    # (0 exploring, 1 diffusing), receivedOpinions.size(), quality, actualOpinion (1 white, 2 black).
    variant trace \
        loop_functions/environment_classification_loop_functions/environment_classification_loop_function.cpp \
        'm_pcRNG->SetSeed(std::clock());' 'm_pcRNG->SetSeed(CSimulator::GetInstance().GetRandomSeed());'
    python3 - "$TH-trace/loop_functions/environment_classification_loop_functions/environment_classification_loop_function.cpp" <<'PY'
import pathlib, sys
path = pathlib.Path(sys.argv[1])
old = "            UpdateCount(collectedData, cell, cPos, opinion, sStateData, id, simulationParam);\n        RandomWalk(movement);\n"
new = old + (
    "        {\n"
    "            CRadians cYaw, cPitch, cRoll;\n"
    "            cEpuck.GetEmbodiedEntity().GetOriginAnchor().Orientation.ToEulerAngles(cYaw, cPitch, cRoll);\n"
    "            std::cout << \"TRACE \" << GetSpace().GetSimulationClock() << ' ' << id << ' '\n"
    "                      << std::setprecision(7) << x << ' ' << y << ' ' << cYaw.GetValue() << ' '\n"
    "                      << (int)sStateData.State << ' ' << cController.GetReceivedOpinions().size() << ' '\n"
    "                      << opinion.quality << ' ' << opinion.actualOpinion << '\\n';\n"
    "        }\n")
text = path.read_text()
if text.count(old) != 1:
    sys.exit(f"trace patch failed: {path}")
path.write_text(text.replace(old, new))
PY
    log "trace lines added to $TH-trace"
  fi
  true
fi

if step argos; then
  # As the thesis's scripts/install_argos.sh: Release, no ld.so.conf, no docs, then delete the
  # built-in e-puck so the demiurge one is used. -w -fpermissive: gcc 12 vs 2018 code.
  rm -rf "$SRCDIR/argos3/build"; mkdir -p "$SRCDIR/argos3/build"
  (cd "$SRCDIR/argos3/build" &&
   cmake -DCMAKE_INSTALL_PREFIX="$PREFIX" -DCMAKE_BUILD_TYPE=Release \
         -DCMAKE_CXX_FLAGS="-w -fpermissive" \
         -DARGOS_INSTALL_LDSOCONF=OFF -DARGOS_DOCUMENTATION=OFF ../src &&
   make -j"$JOBS" && make install)
  rm -rf "$PREFIX/include/argos3/plugins/robots/e-puck" "$PREFIX"/lib/argos3/lib*epuck*.so
fi

if step epuck; then
  # The plugin's camera tools (real-robot vision clients) need Qt5 Widgets, which the simulator
  # build does not: they are built only where Qt5 Widgets is found (no-op if already guarded).
  python3 - "$SRCDIR/argos3-epuck/src/plugins/robots/e-puck/CMakeLists.txt" <<'PY'
import pathlib, sys
p = pathlib.Path(sys.argv[1]); t = p.read_text()
old, new = "  include(VisionTools.cmake)\n", "  if(Qt5Widgets_FOUND)\n    include(VisionTools.cmake)\n  endif()\n"
if new not in t:
    if t.count(old) != 1:
        sys.exit(f"patch failed: {p}: expected one {old!r}")
    p.write_text(t.replace(old, new))
PY
  rm -rf "$SRCDIR/argos3-epuck/build"; mkdir -p "$SRCDIR/argos3-epuck/build"
  (cd "$SRCDIR/argos3-epuck/build" &&
   PKG_CONFIG_PATH="$PREFIX/lib/pkgconfig" cmake -DCMAKE_INSTALL_PREFIX="$PREFIX" \
         -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS="-w -fpermissive" ../src &&
   make -j"$JOBS" && make install)
fi

# Thesis code: no build type and -O0. InitRobots() (bool) falls off its end without a return in
# the classical path; with optimisation that undefined behaviour is not safe, at -O0 (what an
# empty CMAKE_BUILD_TYPE gives, the build the reference data came from) it just returns garbage
# that nobody reads.
build_thesis() {
  local src=$1 dir=$2
  rm -rf "$dir"; mkdir -p "$dir"
  (cd "$dir" &&
   PKG_CONFIG_PATH="$PREFIX/lib/pkgconfig" cmake -DCMAKE_BUILD_TYPE= \
         -DCMAKE_CXX_FLAGS="-O0 -w -fpermissive -I$PREFIX/include" "$src" &&
   make -j"$JOBS")
  ls "$dir"/controllers/epuck_environment_classification/libepuck_environment_classification.so \
     "$dir"/loop_functions/environment_classification_loop_functions/libenvironment_classification_loop_functions.so
}
if step thesis; then
  build_thesis "$TH" "$TH/build"
  [[ -n "${LISTEN_WHOLE:-}" ]] && build_thesis "$TH-lt" "$TH/build_lt"
  [[ -n "${FIXED_SEED:-}" ]] && build_thesis "$TH-fixed" "$TH/build_fixed"
  [[ -n "${TRACE:-}" ]] && build_thesis "$TH-trace" "$TH/build_trace"
  true
fi
log "done: PREFIX=$PREFIX thesis=$TH"
