# Strobel, Castello Ferrer & Dorigo (2018)'s Byzantine sweep, extended to the signed engines:
# 20 robots, 34 % black tiles (difficulty 0.52), 0-9 Byzantine robots of style 5 (always
# black, quality 1.0), every rule, PoW vs PoI vs PoA. 3 x 3 x 10 x 10 = 900 runs.
robots: 20
difficulty: [0.52]
rule: [dmvd, dc, dmmd]
approach: [pow, poi, poa]
byzantine: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9]
byzantine_style: 5
repetitions: 10
seed: 2018
max_time: 5000
comm_range: 0.5
contract: strobel
isolation: composed
jobs: 2
out: results/byzantine
