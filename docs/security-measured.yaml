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
measured:
  - attack: "51 %: selfish miner (style 6), withheld fork without honest votes, released when longer"
    engine: pow
    measured: "1 run per share (6 robots, 300 s): attacker_hash_share 0.30 / 0.50 / 0.80 -> attacker_canonical_share 0.43 / 0.76 / 0.88, max_reorg_depth 4 / 14 / 8, decision_flipped 0 / 1 / 0 (0.30 and 0.80: no consensus in 300 s; baselines: no attacker no consensus, style-5 voter white at 118 s)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach pow --byzantine 0,1 --byzantine-style 5,6 --attacker-hash-share 0.3,0.5,0.8 --repetitions 1 --max-time 300 --out results/attack51"
    finding: "10"
  - attack: "51 %: the same miner without a controller certificate (style 9, self-issued certificate)"
    engine: poi
    measured: "1 run (hash share 0.80): attacker_canonical_share 0.00, 5 blocks rejected `bad_certificate`, consensus white at 155 s"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poi --byzantine 1 --byzantine-style 9 --attacker-hash-share 0.8 --repetitions 1 --max-time 300 --out results/attack51"
    finding: "10"
  - attack: "51 %: selfish miner holding a certificate (style 6)"
    engine: poi
    measured: "1 run: attacker_canonical_share 0.13 (hash power buys nothing; the signer limit and the priority offset bound it), max_reorg_depth 5, consensus white at 190 s"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poi --byzantine 1 --byzantine-style 6 --attacker-hash-share 0.8 --repetitions 1 --max-time 300 --out results/attack51"
    finding: "10"
  - attack: "51 %: selfish miner as a PoA signer (style 6)"
    engine: poa
    measured: "1 run: attacker_canonical_share 0.04, max_reorg_depth 2; no consensus in 300 s (PoA baseline without attacker: 1 of 2 runs without consensus)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poa --byzantine 0,1 --byzantine-style 6 --attacker-hash-share 0.8 --repetitions 1 --max-time 300 --out results/attack51"
    finding: "10"
  - attack: "collusion: k of 6 certified robots censor (style 7), signer limit on / off"
    engine: poi
    measured: "1 run per cell: k = 1 / 2 / 4 -> attacker_canonical_share on 0.15 / 0.37 / 0.42, off 0.10 / 0.42 / 0.39; decision_flipped on 1 / 1 / 0, off 0 / 1 / 0 (baseline k = 0: 3 of 3 correct with the limit on, 0 of 1 consensus with it off)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --approach poi --byzantine 0,1,2,4 --signer-limit true,false --repetitions 1 --max-time 300 --out results/collusion"
    finding: "10"
  - attack: "collusion: k of 6 PoA signers censor (style 7)"
    engine: poa
    measured: "1 run per cell: k = 2 / 4 -> attacker_canonical_share 0.28 / 0.80, decision_flipped 1 / 1 (baseline k = 0: black, 1 run)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --approach poa --byzantine 0,2,4 --repetitions 1 --max-time 300 --out results/collusion"
    finding: "10"
  - attack: "Sybil: forged sender ids on the radio (style 8, classical)"
    engine: all
    measured: "impossible by construction: the arena stamps the true sender, the opinion payload has no id; 1 run: no consensus in 300 s, as the baseline without attacker (1 run)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach classical --byzantine 0,1 --repetitions 1 --max-time 300 --out results/sybil"
    finding: "10"
  - attack: "Sybil: one robot funds 5 fresh keys that register and vote black (style 8)"
    engine: poi
    measured: "**not prevented**: 1 run, decision_flipped 1 (black at 71 s); baseline without attacker: white at 132 s (1 run); PoI certifies sealers, not transaction senders"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach poi --byzantine 0,1 --repetitions 1 --max-time 300 --out results/sybil"
    finding: "10"
