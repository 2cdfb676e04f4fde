# `make demo`, part 2: one short PoI run (chain sealing, votes through the contract) into the
# same results directory as quick.yaml. It may well end at max_time without consensus: it is
# there to show the blockchain path and its chain metrics, not an exit probability.
robots: 8
difficulty: [0.52]
rule: [dc]
approach: [poi]
byzantine: [0]
repetitions: 1
seed: 1
max_time: 300
comm_range: 0.5
contract: strobel
isolation: composed
record: false
jobs: 1
out: results/quick
