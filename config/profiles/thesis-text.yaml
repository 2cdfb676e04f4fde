# Profile "thesis-text": the parameters the thesis text states (chapters 2.3.5, 6 and 7).
# These are the project's defaults; naming the profile only makes the choice explicit.
# Use: ros2 run experiment_manager sweep --profile thesis-text ...   (or `profile: thesis-text`
# in a sweep file). The sweep file and the flags override any key set here.
comm_range: 0.5               # "a communication range of 50 cm"
max_speed: 0.16               # e-puck at 16 cm/s
agent:
  straight_mean_s: 40.0       # straight runs Exp(40 s)
  turn_max_s: 4.5             # turns U(0, 4.5 s)
  dissemination_extra_s: 0.0  # dissemination Exp(g q) (DMMD, DMVD) ...
  dc_duration: g              # ... and Exp(g) for DC
  listen_last_s: 0.0          # opinions heard during the whole dissemination
  broadcast_period_ticks: 10
chain:
  mine_window_s: 30.0         # "during the last 30 seconds of the dissemination state, the robots engaged in mining"
  gossip_while_exploring: true
  quality_steps: 10000
