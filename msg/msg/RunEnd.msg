# Published by the arena when the run ends.
uint64 tick
float64 time_s
bool consensus             # every non-Byzantine robot shows one opinion
uint8 opinion              # that opinion (valid when consensus)
string reason              # consensus | max_time | stopped
uint32 final_white         # non-Byzantine robots showing white at the end
uint32 final_black
float64 wall_s             # wall-clock seconds from tick 0 to the end (the only field that is not deterministic)
