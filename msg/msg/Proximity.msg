# The 8 infrared proximity sensors of an e-puck, in e-puck order ps0..ps7.
# 0 = nothing within range, 1 = touching.
# Bearing of each sensor in degrees from the heading, positive = counter-clockwise (to the
# robot's left), as on the e-puck: ps0 is front-right, ps7 front-left. The arena places its
# rays with these constants and the agent reads them with the same ones.
float32 PS0_DEG=-17.0
float32 PS1_DEG=-49.0
float32 PS2_DEG=-90.0
float32 PS3_DEG=-150.0
float32 PS4_DEG=150.0
float32 PS5_DEG=90.0
float32 PS6_DEG=49.0
float32 PS7_DEG=17.0
float32[8] readings
