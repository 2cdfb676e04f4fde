# A block sealed by a robot (published by the sealer).
uint32 robot_id
uint64 tick
string engine
uint64 number
uint8[] block_hash
uint8[] parent_hash
uint64 timestamp
uint32 tx_count
uint8[] rlp                # the whole block, standard Ethereum RLP
