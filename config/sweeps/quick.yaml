# `make demo`, part 1: a small classical grid that finishes in well under 5 minutes on 2 cores.
# 2 difficulties x 2 rules x 3 repetitions = 12 classical runs; quick-poi.yaml adds one short
# PoI run into the same results directory. Tune max_time / repetitions here if the demo is slow.
robots: 8
difficulty: [0.52, 0.92]
rule: [dmmd, dc]
approach: [classical]
byzantine: [0]
repetitions: 3
seed: 1
max_time: 900
comm_range: 0.5
contract: strobel
isolation: composed
record: false
jobs: 2
out: results/quick
