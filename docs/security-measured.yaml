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
    measured: "3 runs per share (6 robots, DMVD, 1200 s): attacker_hash_share 0.30 / 0.50 / 0.80 -> attacker_canonical_share 0.37 / 0.39 / 0.87, max_reorg_depth 6 / 5 / 9, decision_flipped 3/3 / 2/3 / 3/3; baselines: no attacker 0/3 flipped (3/3 correct), the same black voter without the fork (style 5) 2/3 flipped"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach pow --repetitions 3 --out results/attack51"
    finding: "10"
  - attack: "51 %: the same miner without a controller certificate (style 9, self-issued certificate)"
    engine: poi
    measured: "3 distinct runs (the hash share changes nothing under PoI: the 0.30 / 0.50 / 0.80 runs are identical): attacker_canonical_share 0.00, 9.7 blocks rejected a run (`bad_certificate`), decision_flipped 0/3, consensus 3/3"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poi --repetitions 3 --out results/attack51"
    finding: "10"
  - attack: "51 %: selfish miner holding a certificate (style 6)"
    engine: poi
    measured: "3 distinct runs (identical at every hash share: hash power buys nothing): attacker_canonical_share 0.14, max_reorg_depth 7, **decision_flipped 3/3** -- the withheld fork that drops honest votes still flips a 6-robot PoI swarm (baseline without attacker: 2/3 flipped, 1/3 correct; a weak baseline)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poi --repetitions 3 --out results/attack51"
    finding: "10"
  - attack: "51 %: selfish miner as a PoA signer (style 6)"
    engine: poa
    measured: "3 distinct runs (identical at every hash share): attacker_canonical_share 0.11, max_reorg_depth 3, decision_flipped 2/3 (baseline without attacker: 0/3 flipped, 2/3 correct)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --approach poa --repetitions 3 --out results/attack51"
    finding: "10"
  - attack: "51 %: selfish miner (style 6), 20 robots"
    engine: pow
    measured: "1 run per cell (a picture, not a rate; PoW difficulty 60000 for ~10 s blocks with 19 honest miners): attacker_hash_share 0.30 / 0.50 / 0.80 -> attacker_canonical_share 0.37 / 0.80 / 0.96, max_reorg_depth 5 / 15 / 4, decision_flipped 0 (no consensus by 1200 s) / 1 / 1; without a certificate (style 9, the same attacker: PoW has none) 0.30 / 0.50 -> 0.54 / 0.83, flipped 0 (max_time) / 1; baselines right (no attacker 827 s, black voter without the fork 760 s)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --robots 20 --approach pow --set chain.pow_difficulty=60000 --repetitions 1 --out results/attack51-20"
    finding: "10"
  - attack: "51 %: selfish miner holding a certificate (style 6), 20 robots"
    engine: poi
    measured: "3 runs (one hash share stands for all: PoI has no hash power): attacker_canonical_share 0.058 (about 1 of 20 signers: the signer limit bounds it), max_reorg_depth 5 / 5 / 6, decision_flipped 0/3, correct 3/3 (baselines: no attacker 3/3, the black voter without the fork 3/3)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --robots 20 --approach poi --repetitions 3 --out results/attack51-20"
    finding: "10"
  - attack: "51 %: the same miner without a controller certificate (style 9), 20 robots"
    engine: poi
    measured: "3 runs: attacker_canonical_share 0.00 (68-102 of its blocks rejected a run), decision_flipped 0/3, correct 3/3"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --robots 20 --approach poi --repetitions 3 --out results/attack51-20"
    finding: "10"
  - attack: "51 %: selfish miner as a PoA signer (style 6 / 9), 20 robots"
    engine: poa
    measured: "3 runs each: attacker_canonical_share 0.039 (style 6) / 0.038 (style 9), decision_flipped 1/3 / 0/3 (baselines: no attacker 3/3 correct, black voter without the fork 3/3)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/attack51.yaml --robots 20 --approach poa --repetitions 3 --out results/attack51-20"
    finding: "10"
  - attack: "collusion: k of 6 certified robots censor (style 7), signer limit on / off"
    engine: poi
    measured: "3 runs per cell: k = 1 / 2 / 3 / 4 -> attacker_canonical_share on 0.21 / 0.38 / 0.44 / 0.66, off 0.17 / 0.37 / 0.50 / 0.66 (about k/6 either way: the limit does not bound a cartel below its head count); decision_flipped on 0/3 / 2/3 / 3/3 / 3/3, off 2/3 / 3/3 / 3/3 / 2/3; baseline k = 0 flipped 3/3 (on) and 2/3 (off): the 6-robot PoI DMVD swarm is wrong without attackers too"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --approach poi --repetitions 3 --out results/collusion"
    finding: "10"
  - attack: "collusion: k of 6 PoA signers censor (style 7)"
    engine: poa
    measured: "3 runs per cell: k = 1 / 2 / 3 / 4 -> attacker_canonical_share 0.12 / 0.34 / 0.49 / 0.65, decision_flipped 1/3 / 1/3 / 3/3 / 2/3 (baseline k = 0: 1/3 flipped, 2/3 correct)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --approach poa --repetitions 3 --out results/collusion"
    finding: "10"
  - attack: "collusion: k of 20 certified robots censor (style 7), signer limit on / off"
    engine: poi
    measured: "2 runs per cell: k = 1 / 3 / 5 / 7 / 9 / 11 -> attacker_canonical_share (mean) signer limit on 0.08 / 0.19 / 0.32 / 0.42 / 0.51 / 0.61, off 0.07 / 0.20 / 0.31 / 0.40 / 0.50 / 0.57; decision_flipped on 0/2, 0/2, 1/2, 2/2, 2/2, 2/2, off 0/2, 1/2, 1/2, 2/2, 2/2, 2/2 (baselines k = 0: 2/2 correct either way) -- the limit bounds each colluder's blocks, not the coalition's share, which grows with k"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --robots 20 --approach poi --byzantine 0,1,3,5,7,9,11 --repetitions 2 --out results/collusion20"
    finding: "10"
  - attack: "collusion: k of 20 PoA signers censor (style 7)"
    engine: poa
    measured: "2 runs per cell: k = 1 / 3 / 5 / 7 / 9 / 11 -> attacker_canonical_share (mean) 0.05 / 0.19 / 0.28 / 0.37 / 0.49 / 0.59; decision_flipped 0/2, 0/2, 1/2, 2/2, 2/2, 2/2 (baseline 2/2 correct)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/collusion.yaml --robots 20 --approach poa --byzantine 0,1,3,5,7,9,11 --repetitions 2 --out results/collusion20"
    finding: "10"
  - attack: "Sybil: forged sender ids on the radio (style 8, classical)"
    engine: all
    measured: "impossible by construction (the arena stamps the true sender, the opinion payload has no id), so the attacker is one black voter: 10 runs, decision_flipped 8/10 (baseline without attacker 2/10, 8/10 correct); measured again after the certified-voter contract (8bd9dd5, other keys): the same, 8/10 vs 2/10"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach classical --repetitions 10 --out results/sybil"
    finding: "10"
  - attack: "Sybil: one robot funds 5 fresh keys that register and vote black (style 8)"
    engine: poi
    measured: "**prevented** since 8bd9dd5 (a PoI chain's contract admits a voter only with the controller's certificate for its own address): 10 runs, registered_voters 6 or fewer in every run (mean 5.9: never one of the 5 identities; 5 in one run that ended at 38 s, a robot's registration not yet on the honest chains), decision_flipped 3/10 against a baseline of 4/10 (6/10 correct): the attacker is one black voter. Before 8bd9dd5 (open registration): decision_flipped 8/10 (baseline 4/10)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach poi --repetitions 10 --out results/sybil"
    finding: "10"
  - attack: "Sybil: one robot funds 5 fresh keys that register and vote black (style 8)"
    engine: pow
    measured: "not prevented (keys are free): 10 runs, registered_voters 11 in 9 runs (6 in one), decision_flipped 3/10 (baseline 1/10, 9/10 correct); the earlier 10 runs (other keys): 6/10 (baseline 4/10)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach pow --repetitions 10 --out results/sybil"
    finding: "10"
  - attack: "Sybil: one robot funds 5 fresh keys that register and vote black (style 8)"
    engine: poa
    measured: "not prevented: 10 runs, registered_voters mean 10.5 (the identities in), decision_flipped 4/10 (baseline 0/10, 10/10 correct); the earlier 10 runs (other keys): 5/10 (baseline 4/10)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/sybil.yaml --approach poa --repetitions 10 --out results/sybil"
    finding: "10"
  - attack: "Byzantine voters, style 5 (always black, quality 1.0), 0-9 of 20 robots, DMVD"
    engine: poi
    measured: "**tolerated where classical fails** (Strobel's result), 200 runs, 10 a cell: correct at 0 / 1 / 2 / 3 / 4 / 5 / 6 / 7 / 8 / 9 Byzantine robots PoI 10/10, 10/10, 10/10, 10/10, 10/10, 8/10, 8/10, 8/10, 6/10, 4/10 (Wilson at 4: 0.72-1.00, at 9: 0.17-0.69), classical 10/10, 9/10, 4/10, 0/10, 0/10, 0/10, 0/10, 0/10, 0/10, 1/10 (classical fails from 2-3 of 20 on); Fisher's exact test (report's byzantine_vs_classical.csv): PoI better at every count from 2 to 8 (p 0.011 at 2 and 8, p < 0.001 at 3-7), not shown at 9 (p 0.30); the contract flags 1.0, 1.9, 2.9, 3.9, 4.2, 5.0, 6.1, 6.1, 6.2 of them (mean a run), honest robots 0. Counts 0/3/6/9: 3 of the 10 runs from earlier stops on the contract before `register_certified`; 1/2/4/5/7/8: PoI runs with other keys than the classical ones. An earlier sweep (5 runs a cell): PoI 5/5, 5/5, 2/5 at 3 / 6 / 9, classical 0/5 at every count"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach classical,poi --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach classical,poi --byzantine 1,2,4,5,7,8 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine-b && ros2 run experiment_manager report results/byzantine results/byzantine-b"
    finding: "10"
  - attack: "Byzantine voters, style 5, 3 / 6 / 9 of 20 robots, DMVD"
    engine: pow
    measured: "two sweeps (other keys): correct at 3 / 6 / 9 3/3, 2/3, 1/3 (no Byzantine robot: 3/3), on the contract before `register_certified`; this stop 2/2, 2/2, 1/2 (no Byzantine robot 2/2), flagged 3 and 3 of 3, 6 and 6 of 6, 6 and 8 of 9 -- 5 runs a cell in all: 5/5, 4/5, 2/5 (classical at 10 runs: 0/10, 0/10, 1/10). DC (this stop, 2 a cell): 2/2, 2/2, 0/2, 1/2 at 0 / 3 / 6 / 9, flagged 0 -- as PoI and PoA DC"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach pow --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 2 --max-time 2500 --out results/byzantine-pow"
    finding: "10"
  - attack: "Byzantine voters, style 5, 0-9 of 20 robots, DC"
    engine: poi
    measured: "**not tolerated**: correct at 0-9 Byzantine robots PoI 10/10, 10/10, 10/10, 8/10 (2 at max_time), 3/6, 2/5, 1/10, 0/5, 1/5, 1/10, classical 10/10, 10/10, 10/10, 9/10, 10/10, 4/10, 1/10, 0/10, 0/10, 3/10 -- no better than classical anywhere, worse at 4 (Fisher p 0.036); the contract flags **0 Byzantine robots in every PoI run** (71 runs with Byzantine robots): a quality-1.0 liar wins DC's quality comparison, is assigned black and never votes against its assignment. PoA DC the same: 5/5, 10/10, 9/10, 10/10, 4/10, 2/6, 0/5, 0/5, 0/5, 0/5 at 0-9, 0 flagged, worse than classical at 4 (p 0.011). Counts: classical 10 a cell; PoI 10 at 0-3, 6, 9 and 5-6 at 4, 5, 7, 8. An earlier sweep (5 runs a cell): PoI 4/5, 1/5, 0/5 at 3 / 6 / 9, classical 5/5, 0/5, 1/5; PoW DC (3 runs) 3/3, 1/3, 0/3"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc --approach classical,poi --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc --approach classical,poi --byzantine 1,2,4,5,7,8 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine-b && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc --approach poa --byzantine 0,1,2,3,4,5,6,7,8,9 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine-b && ros2 run experiment_manager report results/byzantine results/byzantine-b"
    finding: "10"
  - attack: "Byzantine voters, style 2 (always black, measured quality), 1-9 of 20 robots"
    engine: poi
    measured: "DMVD: PoI correct at 3 / 6 / 9 5/5, 5/5, 4/5 (flagged 2.6, 4.4, 5.6 of 3, 6, 9; an earlier stop's 3 runs a cell on the same seeds, other keys: 3/3 each), classical at 1-9 10/10, 8/10, 3/10, 1/10, 1/10, 0/10, 1/10, 0/10, 0/10. DC: classical 10/10 at every count 1-9 and PoI 5/5 at 3 / 6 / 9 -- a style-2 robot carries its measured (low) quality, loses DC's quality comparison and cannot pull anyone, unlike style 5 (quality 1.0). DMMD: classical at 1-9 6/10, 5/10, 5/10, 2/10, 0/10, 2/10, 0/10, 0/10, 2/10 (none: 8/10), PoI 5/5 at 3 / 6 / 9 (better than classical at 6 and 9, Fisher p 0.007 each). PoA (3 a cell) at 3 / 6 / 9: DMVD 3/3, 3/3, 2/3 (better than classical at 6, p 0.004, and 9, p 0.038), DC 3/3 each, DMMD 3/3, 3/3, 1/3 (better at 6, p 0.035). Runs that reuse an earlier stop's seed (same run id) replace it in these counts"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc,dmvd,dmmd --approach classical --byzantine 1,2,3,4,5,6,7,8,9 --byzantine-style 2 --repetitions 10 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach poi --byzantine 3,6,9 --byzantine-style 2 --repetitions 5 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc,dmmd --approach poi --byzantine 3,6,9 --byzantine-style 2 --repetitions 5 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd,dc,dmmd --approach poa --byzantine 3,6,9 --byzantine-style 2 --repetitions 3 --max-time 2500 --out results/byzantine && ros2 run experiment_manager report results/byzantine"
    finding: "10"
  - attack: "Byzantine voters, style 5, 0-9 of 20 robots, DMMD"
    engine: poi
    measured: "correct at 0-9 PoI 5/5, 5/5, 5/5, 7/10, 5/5, 4/5, 2/5, 2/5, 1/5, 1/5 (5 a cell, 10 at 3; flagged 0.6, 1.8, 2.7, 3.4, 4.0, 3.6, 4.4, 6.6, 4.6 of 1-9), classical 8/10, 7/10, 5/10, 1/10, 1/10, 0/10, 0/10, 0/10, 1/10, 1/10 -- PoI holds to 5 where classical fails from 3, and degrades from 6 on; Fisher's exact test (report's byzantine_vs_classical.csv): better at 3 (p 0.020), 4 (p 0.002) and 5 (p 0.004), no difference shown elsewhere at 5 runs a cell"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmmd --approach classical --byzantine 0,1,2,3,4,5,6,7,8,9 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmmd --approach poi --byzantine 0,1,2,3,4,5,6,7,8,9 --byzantine-style 5 --repetitions 5 --max-time 2500 --out results/byzantine && ros2 run experiment_manager report results/byzantine"
    finding: "10"
  - attack: "Byzantine voters, style 5, 3 / 6 / 9 of 20 robots, DMVD"
    engine: poa
    measured: "correct at 0-9: 7/7, 5/5, 5/5, 7/7, 5/5, 4/5, 7/7, 4/5, 4/5, 5/7 (7 runs a cell at 0 / 3 / 6 / 9, 5 at the rest), flagged 1.0, 1.8, 2.9, 4.0, 4.0, 5.4, 6.0, 6.8, 4.9 of 1-9 (the earlier stop's 3 a cell at 3 / 6 / 9, other keys and the older contract: 3/3, 3/3, 2/3) -- the contract's mechanism works on any chain whose blocks the Byzantine robots cannot monopolise; PoA holds at 8 where PoI is 2/5; better than classical (Fisher, p < 0.05) at every count from 2 to 9. DMMD (5 a cell) at 0-9: 5/5, 4/5, 5/5, 4/5, 4/5, 5/5, 4/5, 4/5, 3/5, 3/5, flagged 0.8, 1.8, 2.4, 3.0, 4.6, 4.2, 6.0, 6.6, 6.4 of 1-9; better than classical at every count from 3 to 7 (p 0.017 at 3 and 4, 0.0003 at 5, 0.004 at 6 and 7). DC at 0-9: 5/5, 10/10, 9/10, 10/10, 4/10, 2/6, 0/5, 0/5, 0/5, 0/5, flagged 0 in every run -- like PoI DC, no better than classical (worse at 4: 4/10 against 10/10, p 0.011)"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach poa --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 7 --max-time 2500 --out results/byzantine-poa && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd,dmmd --approach poa --byzantine 0,1,2,3,4,5,6,7,8,9 --byzantine-style 5 --repetitions 5 --max-time 2500 --out results/byzantine-poa && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dc --approach poa --byzantine 0,1,2,3,4,5,6,7,8,9 --byzantine-style 5 --repetitions 10 --max-time 2500 --out results/byzantine-poa && ros2 run experiment_manager report results/byzantine-poa"
    finding: "10"
  - attack: "Byzantine voters, style 5 (always black, quality 1.0), 3 / 6 / 9 of 20 robots: what the decision contract flags (this stop's sweep, all three rules)"
    engine: poi
    measured: "3 runs per cell (other seeds than the rows above). Correct runs at 0 / 3 / 6 / 9: DMVD 3/3, 3/3, 2/3, 2/3 (classical 3/3, 0/3, 0/3, 0/3); DC 3/3, 3/3, 0/3, 0/3 (classical 3/3, 2/3, 0/3, 1/3); DMMD 3/3, 0/3, 3/3, 3/3 (classical 3/3, 1/3, 0/3, 1/3); PoI DMMD at 3 run 7 more times (same results directory: `--rule dmmd --approach poi --byzantine 3 --repetitions 10`): 5/10 correct, flagged 2.4 of 3 (wrong runs 2.0, right runs 2.8), so the 0/3 was partly chance. Byzantine robots flagged by the contract at the end (mean per run of the median over honest chains): DMVD 3.0 of 3, 4.0 of 6, 6.7 of 9; DMMD 1.7, 4.0, 6.0; **DC 0 of 3, 6 and 9 in every run** (a style-5 robot wins DC's quality comparison, is assigned black, never votes against its assignment, so Strobel's mechanism never fires); honest robots flagged: 0 in every run"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd,dc,dmmd --approach classical,poi --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 3 --max-time 2500 --out results/byzantine && ros2 run experiment_manager report results/byzantine"
    finding: "10"
  - attack: "Byzantine voters, style 2 (always black, measured quality), 3 / 6 / 9 of 20 robots: what the decision contract flags (this stop's sweep, all three rules)"
    engine: poi
    measured: "3 runs per cell: PoI correct 3/3 in all 9 cells (DMVD, DC, DMMD at 3 / 6 / 9); classical DMVD 1/3, 0/3, 0/3, DC 3/3, 3/3, 3/3, DMMD 1/3, 0/3, 1/3. Flagged (mean per run): DMVD 3.0 of 3, 5.7 of 6, 9.0 of 9; DC 2.3, 3.3, 3.3; DMMD 2.3, 6.0, 5.7; honest robots flagged: 0 in every run"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd,dc,dmmd --approach classical,poi --byzantine 3,6,9 --byzantine-style 2 --repetitions 3 --max-time 2500 --out results/byzantine-style2 && ros2 run experiment_manager report results/byzantine results/byzantine-style2"
    finding: "10"
  - attack: "Byzantine voters, style 5, 3 / 6 / 9 of 20 robots: what the decision contract flags (DMVD 3 runs per cell, DC and DMMD 1)"
    engine: poa
    measured: "DMVD now 3 runs per cell (2 more this stop): correct at 0 / 3 / 6 / 9 3/3, 3/3, 3/3, 2/3, flagged (per run) 3,3,3 of 3; 1,6,6 of 6; 9,6,9 of 9. The rest 1 run per cell: DC 1/1, 1/1, 0/1, 0/1 (flagged 0 of 3, 0 of 6, 0 of 9; the 6-robot run wrong after 1267 s); DMMD 1/1 at every count (flagged 3 of 3, 6 of 6, 0 of 9 in a run that ended in 24 s); honest robots flagged: 0"
    command: "ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd,dc,dmmd --approach poa --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 1 --max-time 2500 --out results/byzantine-poa && ros2 run experiment_manager sweep --config config/sweeps/byzantine.yaml --rule dmvd --approach poa --byzantine 0,3,6,9 --byzantine-style 5 --repetitions 3 --max-time 2500 --out results/byzantine-poa"
    finding: "10"
