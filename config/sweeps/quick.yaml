# What `make demo` runs: classical vs Proof of Identity on an easy and a hard floor, two
# rules, three repetitions (24 runs, every run recorded to a bag), in under 5 minutes on 2 cores.
robots: 8
difficulty: [0.52, 0.92]
rule: [dmmd, dc]
approach: [classical, poi]
byzantine: [0]
repetitions: 3
seed: 1
max_time: 600
comm_range: 0.5
contract: strobel
isolation: composed
record: true
jobs: 2
out: results/demo
