# Arena -> robot, once per tick in which the robot is stepped: everything it senses at that tick.
uint64 tick
uint32 robot_id
bool final                 # the run has ended at this tick: publish final state and chain status
bool resumed               # the arena resumed you from a turn (your resume_*) since your last step
GroundColour ground
Proximity proximity
RadioPacket[] radio        # packets delivered at this tick (sorted by sender id, then send order)
