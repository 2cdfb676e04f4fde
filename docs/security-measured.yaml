# Measured rows of docs/security.md (issue 10: attack experiments). tools/security_table.py
# reads this file and renders one row per entry in the "Measured" section; each row must name
# the command that reproduces its figure.
#
# measured:
#   - attack: "junk orphan flood, 4 packets a tick from one radio"   # as in the table, or new
#     engine: poi            # poi | pow | poa | all | controller
#     measured: "0 own transactions delayed over 300 s"               # the figure, with units
#     command: "ros2 run experiment_manager sweep --config config/sweeps/attack-orphans.yaml --out results/attack"
#     source: "results/attack/results.csv"                          # optional: where it is read
#     finding: "2"                                                  # optional: issue 9 finding
measured: []
