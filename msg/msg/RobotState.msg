# A robot's decision state, published whenever it changes (and once more when the run ends).
uint8 PHASE_EXPLORATION=0
uint8 PHASE_DISSEMINATION=1
uint8 OPINION_WHITE=0
uint8 OPINION_BLACK=1

uint32 id
uint64 tick
uint8 opinion
float32 quality
uint8 phase
bool byzantine
bool final
float32 estimate   # the estimate task: estimate of the white share (NaN before the first update); 0 otherwise
int32 heard        # distinct senders heard in the last dissemination (classical backends); -1 before the first decision or when the backend does not count them
