# Profile "thesis-code": what the thesis's published ARGoS code (after Strobel et al. 2018) runs;
# see docs/thesis-vs-code.md and tools/thesis_reference/ (that code built and run: its
# classical runs do not give the export's DMVD/DMMD times either, so the export came from a
# variant that is not published).
# Use: ros2 run experiment_manager sweep --profile thesis-code --config config/sweeps/thesis.yaml
comm_range: 0.22              # range-and-bearing range in the experiment files (text: 50 cm)
max_speed: 0.10               # wheel velocity 10 cm/s (text: 16 cm/s)
agent:
  straight_mean_s: 20.0       # the walk timer runs down twice a tick: straight runs ~20 s mean
  turn_max_s: 2.25            # turns of U(0, 45) ticks on the same twice-decremented timer: U(0, 2.25 s)
  dissemination_extra_s: 3.0  # dissemination Exp(g q) + 3 s ...
  listen_last_s: 3.0          # ... listening only in its last 3 s (30 ticks)
  dc_duration: g_majority     # DC disseminates Exp(g p), p = the arena's majority share
  broadcast_period_ticks: 1   # the range-and-bearing packet goes out every tick
  heard_keep: first           # receivedOpinions saves a sender's first packet and skips the rest
  dmmd_overflow: keep         # MajorityRule does nothing when more than num_pack_saved (2) opinions came in
  avoidance: vector           # ControlStep: pivot on one wheel unless the mean proximity vector is within 10 deg ahead and < 0.5
chain:
  mine_window_s: 3.0          # mining in the last 30 ticks of dissemination and while awaiting the decision
  gossip_while_exploring: false  # explorers drop their peers
  quality_steps: 100          # (uint)(quality * 100) on chain
  poi_offset_rule: thesis_code  # calculateTime: (1 / i) * n in integers (only the parent counts), slot truncated
signer_limit: [false]         # the thesis's PoI (calculateTime) has no signer limit; ours is an addition
arena:
  proximity_model: argos      # the demiurge e-puck's 8 rays (11.25 deg + k 45 deg) and quadratic response ...
  proximity_range_m: 0.05     # ... over 5 cm (docs/fidelity.md, calibration)
