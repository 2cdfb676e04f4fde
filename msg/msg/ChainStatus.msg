# A robot's view of its own chain, published when it changes (and once more when the run ends).
uint32 robot_id
uint64 tick
string engine              # poi | pow | poa
uint64 height
uint8[] head_hash
uint32 forks               # competing blocks seen at an already-known height
uint32 reorgs
uint32 orphaned_blocks     # blocks that left the canonical chain in re-orgs
uint32 rejected_blocks     # blocks that failed validation, all reasons (sum)
string[] reject_reasons    # rejection rule names, sorted
uint32[] reject_counts     # count per reason, same order
uint32 deferred_blocks     # "not yet" outcomes: unknown parent, future timestamp (not failures)
uint32 equivocations       # blocks rejected as a second block of one signer at one height
uint32 blocks_sealed
uint32 txs_sent
uint32 mempool
float64 seal_cpu_s
float64 verify_cpu_s
bool final
uint32 max_reorg_depth     # most canonical blocks one re-org took off this robot's chain
uint32[] canonical_blocks_by_robot  # final status only: canonical blocks sealed by each robot id
bool[] flagged_byzantine_by_robot   # final status only: robot id flagged Byzantine by the contract at my head
uint32 registered_voters   # final status only: identities registered in the strobel contract at my head (robot_count)
