# The 51 % attack (issue 10): one attacker miner (Byzantine style 6: black votes with quality
# 1.0, plus a withheld private fork that carries only its own transactions, released when
# longer than the public chain; epuck_agent.attacks) holding 30-80 % of the PoW hash power.
# The same attacker under PoI with a certificate (style 6: bounded by the signer limit),
# under PoI without one (style 9: it seals with a self-issued certificate), and under PoA
# (style 9 = style 6 there: PoW and PoA have no certificates). byzantine 0 and style 5 (the same
# black voter, no chain attack) are the baselines.
# attacker_hash_share is an axis for PoW only: PoI and PoA blocks cost no hashing, a run there
# is the same at any share, so each of their attack settings runs once (share left empty).
# Columns: attacker_hash_share, attacker_canonical_share, max_reorg_depth, decision_flipped.
robots: 6
difficulty: [0.52]
rule: [dmvd]
approach: [pow, poi, poa]
byzantine: [0, 1]
byzantine_style: [5, 6, 9]   # 5: the same black voter without a chain attack (once per approach)
attacker_hash_share: [0.3, 0.5, 0.8]
repetitions: 3
seed: 51
max_time: 1200
comm_range: 0.5
contract: strobel
isolation: composed
jobs: 2
chain:
  hash_budget: 40          # per honest robot; the attacker's budget follows attacker_hash_share
  pow_difficulty: 16000    # ~10 s blocks with 4 honest robots hashing in their windows
out: results/attack51
