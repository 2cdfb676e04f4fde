# The colour of the floor tile under a robot's ground sensor.
uint8 WHITE=0
uint8 BLACK=1

uint8 colour
uint32 white_ticks   # ticks spent on white since the robot was last stepped (the arena samples while it sleeps)
uint32 black_ticks   # ticks spent on black since the robot was last stepped
