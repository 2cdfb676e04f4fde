# The 8 infrared proximity sensors of an e-puck, in e-puck order
# (about +17, +49, +90, +150, -150, -90, -49, -17 degrees from the heading).
# 0 = nothing within range, 1 = touching.
float32[8] readings
