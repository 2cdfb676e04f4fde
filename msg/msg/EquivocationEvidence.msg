# Two headers sealed by one signer at one height, seen by robot ``robot_id`` (who rejected the
# second with rule ``equivocation``). Published on /swarm_controller/evidence; the controller
# checks both seals and certificates itself and may revoke the signer.
uint32 robot_id            # the reporting robot
uint64 number              # block height of both headers
uint8[] signer             # 20-byte address the reporter recovered (the controller re-derives it)
uint8[] header_a           # RLP of the London header stored first
uint8[] header_b           # RLP of the rejected London header
