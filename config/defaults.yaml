# Defaults of every sweep key (experiment_manager.spec.keys.DEFAULTS / spec.sections.SECTION_SCHEMA;
# test_experiment_config.py checks this file against the code). A sweep file or a flag
# overrides any of them; flags win over the file. On the command line a key is a flag with
# dashes (byzantine_style -> --byzantine-style), list values are comma-separated
# (--rule dmmd,dc --difficulty 0.52,0.92), and a section parameter is --set agent.listen_s=2.

task: decision             # decision: agree on the majority colour (rules dmvd | dc | dmmd) |
                           # estimate: agree on the white share (Strobel 2023; rules averaging | wmsr
                           # on classical, economy on the chains); with estimate, rule, byzantine_style
                           # and contract not given are averaging, 1 and economy
robots: 10                 # swarm size, Byzantine robots included (>= 1)
difficulty: [0.52]         # black/white tile ratio(s), each > 0 and < 1 (white is the majority);
                           # black share = difficulty / (1 + difficulty)
rule: [dmvd]               # decision rule(s): dmvd | dc | dmmd
approach: [classical]      # approach(es): classical | pow | poi | poa
byzantine: [0]             # number(s) of Byzantine robots (>= 0, fewer than robots)
byzantine_style: 5         # style(s) of the Byzantine robots (a list like byzantine, or one value):
                           # 1 always white, 2 always black, 3 half/half, 5 always black with quality 1.0;
                           # 5 plus a chain attack (epuck_agent.attacks): 6 selfish mining, 7 collusion,
                           # 8 Sybil identities, 9 selfish mining without a PoI certificate
repetitions: 10            # runs per setting (>= 1)
seed: 0                    # sweep seed; each run's seed = sha256(seed, robots, run identity)
max_time: 5000.0           # simulated seconds before a run stops without consensus (> 0)
max_wall_s: null           # wall seconds one run may take before it is stopped as timed out;
                           # null: 120 + 2 x max_time (more below arena.pace 1); bounds: docs/limits.md
jobs: 1                    # runs executed in parallel (>= 1)
out: results/sweep         # results directory (results.csv, results.sqlite, bags, report/)
isolation: composed        # composed: all nodes in one process | process: one process per node | groups:K: the robots over K processes
contract: strobel          # strobel: Byzantine.sol semantics on the EVM | native: Python rules |
                           # economy: Strobel 2023's token economy (the estimate task)
record: null               # record bags: true | false | null (the runner's default)
comm_range: 0.5            # radio range (m); the thesis states 50 cm, Strobel's configs 0.22 m
max_speed: 0.16            # maximum wheel speed (m/s)
radio_loss: 0.0            # probability that a radio packet is lost, in [0, 1)
attacker_hash_share: []    # attacks (byzantine_style 6-9): the attackers' share(s) of the PoW hash power,
                           # each in [0, 1); [] = every robot mines with chain.hash_budget
signer_limit: [true]       # PoI signer limit on and/or off ([true, false] runs both)
profile: null              # parameter profile (config/profiles/NAME.yaml) under the file and flags:
                           # thesis-text (= these defaults) | thesis-code (what made the thesis's export)

agent:                          # epuck_agent.config.AgentConfig (see its docstrings)
  exploration_mean_s: 10.0
  dissemination_g_s: 10.0
  dissemination_extra_s: 0.0
  listen_last_s: 0.0
  dc_duration: g                # g: DC disseminates Exp(g) (text); g_majority: Exp(g * majority share) (code)
  straight_mean_s: 40.0
  turn_max_s: 4.5
  avoid_threshold: 0.1
  front_sensors: [0, 1, 6, 7]
  avoidance: front_threshold      # front_threshold: turn on the spot while a front sensor reads >= avoid_threshold |
                                 # vector: the thesis's code (pivot on one wheel off the mean reading vector)
  avoid_alpha_deg: 10.0          # vector: go on while the mean vector is within this of ahead ...
  avoid_delta: 0.5               # ... and shorter than this
  ticks_per_second: 10
  heard_window: 2
  broadcast_period_ticks: 10
  heard_keep: latest             # which packet of a sender counts: latest | first (the thesis's code)
  dmmd_overflow: window          # DMMD with more senders than heard_window: window | keep (the thesis's code: no change)
  estimate_own_weight: 0.2       # estimate task: x <- (1 - w) * mix + w * own measurement after each dissemination
  wmsr_f: 1                      # estimate task, W-MSR: drop the F highest values above and F lowest below mine

arena:                          # arena_sim.config.ArenaConfig
  arena_size_m: 2.0
  tiles_per_side: 20
  robot_radius_m: 0.035
  axle_length_m: 0.053
  proximity_range_m: 0.07
  proximity_model: linear        # linear: reading 1 - d / range at the e-puck's sensor angles | argos: ARGoS's e-puck
  max_inbox: 256
  ticks_per_second: 10
  physics_substeps: 5
  pace: 0.0                      # 0 = lockstep as fast as possible; 1.0 = real time
  observer_period_ticks: 10      # ticks between /arena/poses and /arena/radio
  robot_timeout_s: 30.0          # wall seconds without an answer before a robot counts as dead
  stop_rule: honest              # honest: the run ends when the non-Byzantine robots agree (Strobel's
                                 # sub-swarm consensus) | all: when every robot agrees (the thesis's code)
  estimate_tolerance: 0.02       # estimate task: the run ends once the counted estimates lie within this (max - min)

chain:                          # epuck_agent.chain_adapter.CHAIN_PARAMETERS
  pow_difficulty: 400000         # constant PoW difficulty: ~10 s blocks with 10 miners at hash_budget 400
  pow_timing: drawn              # drawn | searched: the PoW solution's tick drawn from its law (candidate built then) or found by hashing tick by tick
  pow_work_scale: 40             # k: headers carry pow_difficulty/k, robots try hash_budget/k keccaks a tick: same chance per tick, k x less work (must divide pow_difficulty)
  hash_budget: 400               # PoW hashes each robot may try per tick (its mining power)
  hash_budget_by_robot: {}       # per-robot overrides {robot_id: hashes per tick}, e.g. a strong miner
  block_period_s: 1              # minimum block interval for PoI/PoA (s)
  mine_always: false             # seal in every phase (default: only while disseminating, as Strobel)
  vote_period_ticks: 5           # DMVD/DMMD vote every N ticks while disseminating
  mine_window_s: 30.0            # seal in the last N s of dissemination and while awaiting the decision (0 = all of it)
  gossip_while_exploring: true   # false: explorers drop chain traffic (the thesis's code)
  quality_steps: 10000           # on-chain quality truncated to 1/N (the thesis's code: 100)
  poi_offset_rule: exact         # PoI slot: exact (thesis text Eq. 6.1/6.2) | thesis_code (its Go code: only the parent counts)
  certificate_validity_s: 1000000  # PoI certificate lifetime (sim s), fixed: runs do not depend on max_time
  sybil_identities: 5             # fresh identities a style-8 (Sybil) attacker funds and votes with (<= 32)
  # the token economy (contract: economy, the estimate task on a chain; Strobel 2023's experiment_volker.sol)
  economy_initial_balance: 0     # tokens at registration (Strobel: none, the basic income pays the first tickets)
  economy_ticket_price: 40       # tokens a submitted estimate costs
  economy_threshold: 1000000     # paid back when within this of the mean (1e-7 of a share: 0.1)
  economy_tau: 20000             # converged once a round moves the mean less than this (1e-7 of a share)
  economy_ubi_value: 20          # basic income per step of Strobel's block-height table
  economy_ubi_block_unit: 1      # chain blocks per block of that table
  economy_min_round_robots: 5    # a round closes only with at least this many robots registered
  peer_model: radio              # radio: chain traffic in range | geth: over peer links as the thesis's controller set them
  peer_link_lag_s: 1.0           # geth: a peer add/remove takes effect this late (a background geth attach; an estimate)
  peer_drop: unheard             # geth: unheard (the published code: peers = robots heard at that tick) | explore
