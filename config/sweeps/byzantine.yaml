# Strobel, Castello Ferrer & Dorigo (2018)'s Byzantine sweep, complete and extended to the
# signed engines: 20 robots, 34 % black tiles (difficulty 0.52), 0-9 Byzantine robots of
# style 5 (always black, quality 1.0) and of style 2 (always black), every rule, the
# classical approach against PoW, PoI and PoA, 10 repetitions.
# Runs: 4 approaches x 3 rules x (1 + 9 x 2 styles) x 10 = 2280 (0 Byzantine robots have
# no style and run once). The run ends when every non-Byzantine robot agrees
# (arena.stop_rule: honest, Strobel's sub-swarm consensus).
# `ros2 run experiment_manager report results/byzantine` draws exit probability vs
# Byzantine robots per approach, one panel per rule and style (byzantine.png), and the table.
robots: 20
difficulty: [0.52]
rule: [dmvd, dc, dmmd]
approach: [classical, pow, poi, poa]
byzantine: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
byzantine_style: [5, 2]
repetitions: 10
seed: 2018
max_time: 5000
comm_range: 0.5
contract: strobel
isolation: composed
jobs: 2
out: results/byzantine
arena:
  stop_rule: honest
