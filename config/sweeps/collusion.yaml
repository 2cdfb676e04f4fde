# Collusion (issue 10): k of n certified robots collude (Byzantine style 7: black votes with
# quality 1.0, every block they seal carries only the cartel's transactions, they seal at
# every opportunity), k = 1 .. floor(n/2) + 1, with the PoI signer limit on and off, and
# under PoA (its signer limit is always on). Columns: attacker_canonical_share,
# decision_flipped, consensus; signer_limit says which PoI variant a row ran.
robots: 6
difficulty: [0.52]
rule: [dmvd]
approach: [poi, poa]
byzantine: [0, 1, 2, 3, 4]
byzantine_style: [7]
signer_limit: [true, false]
repetitions: 3
seed: 77
max_time: 1200
comm_range: 0.5
contract: strobel
isolation: composed
jobs: 2
out: results/collusion
