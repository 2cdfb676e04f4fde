# The thesis's benchmark (section 8.4, Table 29; Figures 15 and 16):
# 10 robots, 8 difficulties x 3 decision rules x 3 approaches x 10 repetitions = 720 runs.
# Compare with the thesis export (data/reference/thesis-export.csv) or, for classical runs, the
# published code's own runs (data/reference/published-code-classical.csv):
#   report results/thesis --compare thesis-export
robots: 10
difficulty: [0.52, 0.56, 0.61, 0.67, 0.72, 0.79, 0.85, 0.92]
rule: [dmvd, dc, dmmd]
approach: [classical, pow, poi]
byzantine: [0]
byzantine_style: 5          # irrelevant without Byzantine robots
repetitions: 10
seed: 2023
# The thesis tool had no time cap; its slowest run took 9440 s. Runs still undecided at
# max_time count as failures (no correct consensus).
max_time: 10000
# Radio range, speed and the rest come from the profile: the defaults (= --profile thesis-text)
# or --profile thesis-code, the parameters that produced the published export:
#   sweep --config config/sweeps/thesis.yaml --profile thesis-code --out results/thesis-code
contract: strobel
isolation: composed
jobs: 2
out: results/thesis
