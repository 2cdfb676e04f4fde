# Radio traffic since the previous summary.
uint64 tick
uint32 packets_sent
uint32 packets_delivered
uint32 packets_dropped
uint64 bytes_sent
uint8[] kinds              # packet kind
uint32[] kind_counts       # packets sent of that kind
