# Ground-truth poses of every robot (published at a lower rate than the tick, for observers and bags).
uint64 tick
uint32[] ids
float32[] x
float32[] y
float32[] theta
