# Sybil (issue 10): one attacker (Byzantine style 8) tries to vote as many robots.
# classical: forged sender ids -- the arena stamps every radio packet with its true sender
#   and the opinion payload carries no id, so a forgery cannot leave the robot (it votes
#   as one style-5 robot);
# pow / poi / poa: it funds chain.sybil_identities fresh keys from its own account; each
#   registers black in the contract and votes black with quality 1.0. Keys are free under
#   every engine; PoI certifies who seals blocks, not who sends transactions.
# byzantine 0 is the baseline.
robots: 6
difficulty: [0.52]
rule: [dmvd]
approach: [classical, pow, poi, poa]
byzantine: [0, 1]
byzantine_style: [8]
repetitions: 3
seed: 88
max_time: 1200
comm_range: 0.5
contract: strobel
isolation: composed
jobs: 2
chain:
  sybil_identities: 5
out: results/sybil
