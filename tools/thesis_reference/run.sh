#!/usr/bin/env bash
# run.sh PREFIX OUT.csv [REPS] [RULES] — classical runs of the thesis's published ARGoS code.
#
# For each rule in RULES (default "1 2 3"; 1 DMVD, 2 DC, 3 DMMD), black share in PBS (default
# 34 36 ... 48) and repetition s = 1..REPS (default 10): the experiment file is generated from
# experiments/epuck_EC_locale_template.argos with the same sed substitutions as the thesis's
# scripts/start_experiment.sh (node 0, 10 robots, R0 = B0 = 5, classical, consensus label
# "pow"), except random_seed="0" (ARGoS seeds from the clock) becomes the fixed seed
# s*100 + pb + SEED_OFFSET (the loop functions still reseed their own RNG from std::clock(), so
# runs of the default build are not repeatable; BUILD=build_fixed, see build.sh). argos3 runs until consensus; its "RESULT {json}" line is appended to
# OUT.csv.res.txt as "RULE PB s JSON" and OUT.csv is rewritten from that file by to_csv.py.
# Resume-safe: runs already in OUT.csv.res.txt with a result are skipped.
#
# Environment:
#   THESIS_DIR   patched thesis checkout (default PREFIX/src/blockchain-swarm-robotics)
#   BUILD        build dir inside it (default build; build_lt = listen-whole ablation,
#                build_fixed = repeatable seeding)
#   TEMPLATE     template (default THESIS_DIR/experiments/epuck_EC_locale_template.argos)
#   THREADS      ARGoS <system threads> (default 0 = what published-code-classical.csv used;
#                start_experiment.sh itself sets 20)
#   SEED_OFFSET  default 0 (published-code-classical.csv); the ablations used 7
#   PBS          black percentages (default "34 36 38 40 42 44 46 48")
#   TIMEOUT      seconds per run (default 900)
#   TRACE_DIR    with BUILD=build_trace: the TRACE lines of each run go to TRACE_DIR/rule*_black*_run*_seed*.trace
#   WORKDIR      generated .argos files and the loop functions' data files (default OUT.csv.work)
set -euo pipefail

PREFIX=$(cd "${1:?usage: run.sh PREFIX OUT.csv [REPS] [RULES]}" && pwd)
OUT=${2:?usage: run.sh PREFIX OUT.csv [REPS] [RULES]}
REPS=${3:-10}
RULES=${4:-1 2 3}
HERE=$(cd "$(dirname "$0")" && pwd)
THESIS_DIR=$(cd "${THESIS_DIR:-$PREFIX/src/blockchain-swarm-robotics}" && pwd)
BUILD=${BUILD:-build}
TEMPLATE=${TEMPLATE:-$THESIS_DIR/experiments/epuck_EC_locale_template.argos}
THREADS=${THREADS:-0}
SEED_OFFSET=${SEED_OFFSET:-0}
PBS=${PBS:-34 36 38 40 42 44 46 48}
TIMEOUT=${TIMEOUT:-900}
TRACE_DIR=${TRACE_DIR:-}
[[ -n "$TRACE_DIR" ]] && { mkdir -p "$TRACE_DIR"; TRACE_DIR=$(cd "$TRACE_DIR" && pwd); }
mkdir -p "$(dirname "$OUT")"; OUT=$(cd "$(dirname "$OUT")" && pwd)/$(basename "$OUT")
WORKDIR=${WORKDIR:-$OUT.work}; mkdir -p "$WORKDIR"; WORKDIR=$(cd "$WORKDIR" && pwd)
RES=$OUT.res.txt; touch "$RES"

[[ -x "$PREFIX/bin/argos3" ]] || { echo "no $PREFIX/bin/argos3 (run build.sh first)" >&2; exit 1; }
for lib in controllers/epuck_environment_classification/libepuck_environment_classification.so \
           loop_functions/environment_classification_loop_functions/libenvironment_classification_loop_functions.so; do
  [[ -f "$THESIS_DIR/$BUILD/$lib" ]] || { echo "missing $THESIS_DIR/$BUILD/$lib" >&2; exit 1; }
done
export ARGOS_PLUGIN_PATH=$PREFIX/lib/argos3 LD_LIBRARY_PATH=$PREFIX/lib/argos3${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}

# start_experiment.sh's values for node 0 ($1=0), paths under THESIS_DIR / WORKDIR.
BASE=$THESIS_DIR
BASEDIR="${BASE}/controllers/epuck_environment_classification/"
BLOCKCHAINPATH="$WORKDIR/eth_data_para0/data"
MINERID=120; MINERNODE=0; BASEPORT=33000
MAPPINGPATH="${BASE}/experiments/config0.txt"
NUMRUNS=1; MININGDIFF=1000000; USEMULTIPLENODES=true; USEBACKGROUNDGETHCALLS=true
REGENERATEFILE="$WORKDIR/regenerate0.sh"
USECLASSICALAPPROACH=true; REALTIME=false; SUBSWARMCONSENSUS=false
CONSENSUS_ALGORITHM=pow; SC_URI="http://localhost:8080"; REDIS_URI="tcp://localhost:6379"
BYZANTINESWARMSTYLE=0; y=0; k=10; R0=$((k / 2)); B0=$((k / 2))

done_run() { grep -q "^$1 $2 $3 {" "$RES"; }
n_new=0; n_fail=0
for DECISIONRULE in $RULES; do
  DATADIR="$WORKDIR/data/experiment1_decision${DECISIONRULE}-node0/"; mkdir -p "$DATADIR"
  for PERCENT_BLACK in $PBS; do
    PERCENT_WHITE=$((100 - PERCENT_BLACK))
    for i in $(seq 1 "$REPS"); do
      done_run "$DECISIONRULE" "$PERCENT_BLACK" "$i" && continue
      SEED=$((i * 100 + PERCENT_BLACK + SEED_OFFSET))
      RADIX=$(printf 'num%d_black%d_byz%d_run%d' $k $PERCENT_BLACK $y $i)
      CFG="$WORKDIR/epuck0.argos"
      sed -e "s|REDIS_URI|${REDIS_URI}|g" -e "s|SC_URI|${SC_URI}|g" -e "s|CONSENSUS_ALGORITHM|${CONSENSUS_ALGORITHM}|g" -e "s|BASERAW|${BASE}|g" -e "s|BASEDIR|${BASEDIR}|g" -e "s|NUMRUNS|$NUMRUNS|g" -e "s|DATADIR|$DATADIR|g" -e "s|RADIX|$RADIX|g" -e "s|NUMROBOTS|$k|g" -e "s|R0|$R0|g" -e "s|B0|$B0|g" -e "s|PERCENT_BLACK|$PERCENT_BLACK|g" -e "s|PERCENT_WHITE|$PERCENT_WHITE|g" -e "s|DECISIONRULE|$DECISIONRULE|g" -e "s|USEMULTIPLENODES|$USEMULTIPLENODES|g" -e "s|MININGDIFF|$MININGDIFF|g" -e "s|MINERNODE|$MINERNODE|g" -e "s|MINERID|$MINERID|g" -e "s|BASEPORT|${BASEPORT}|g" -e "s|USEBACKGROUNDGETHCALLS|$USEBACKGROUNDGETHCALLS|g" -e "s|BLOCKCHAINPATH|$BLOCKCHAINPATH|g" -e "s|MAPPINGPATH|$MAPPINGPATH|g" -e "s|THREADS|$THREADS|g" -e "s|USECLASSICALAPPROACH|$USECLASSICALAPPROACH|g" -e "s|NUMBYZANTINE|$y|g" -e "s|BYZANTINESWARMSTYLE|$BYZANTINESWARMSTYLE|g" -e "s|SUBSWARMCONSENSUS|$SUBSWARMCONSENSUS|g" -e "s|REGENERATEFILE|$REGENERATEFILE|g" -e "s|REALTIME|$REALTIME|g" \
          -e "s|random_seed=\"0\"|random_seed=\"$SEED\"|" "$TEMPLATE" > "$CFG"
      [[ "$BUILD" != build ]] && sed -i "s|\./build/|./$BUILD/|g" "$CFG"
      grep -q "random_seed=\"$SEED\"" "$CFG" || { echo "seed substitution failed in $CFG" >&2; exit 1; }
      # The library paths in the template are relative (./build/...): run from THESIS_DIR.
      if [[ -n "$TRACE_DIR" ]]; then  # BUILD=build_trace: keep the TRACE lines, one file a run
        TR="$TRACE_DIR/rule${DECISIONRULE}_black${PERCENT_BLACK}_run${i}_seed${SEED}.trace"
        (cd "$THESIS_DIR" && timeout "$TIMEOUT" "$PREFIX/bin/argos3" -c "$CFG" 2>/dev/null |
            grep -E '^(TRACE|RESULT) |RESULT \{' > "$TR.part" || true)
        R=$(grep -m1 'RESULT {' "$TR.part" | sed 's/.*RESULT //' || true)
        grep '^TRACE ' "$TR.part" > "$TR" || true; rm -f "$TR.part"
      else
        R=$(cd "$THESIS_DIR" && timeout "$TIMEOUT" "$PREFIX/bin/argos3" -c "$CFG" 2>/dev/null |
            grep -m1 'RESULT {' | sed 's/.*RESULT //' || true)
      fi
      echo "$DECISIONRULE $PERCENT_BLACK $i $R" >> "$RES"
      if [[ -n "$R" ]]; then n_new=$((n_new + 1)); else n_fail=$((n_fail + 1)); echo "no result: rule $DECISIONRULE pb $PERCENT_BLACK rep $i seed $SEED" >&2; fi
      python3 "$HERE/to_csv.py" "$RES" -o "$OUT" 2>/dev/null
    done
  done
done
python3 "$HERE/to_csv.py" "$RES" -o "$OUT" --summary
echo "[run.sh] $n_new new run(s), $n_fail without result; rows in $OUT, raw lines in $RES"
