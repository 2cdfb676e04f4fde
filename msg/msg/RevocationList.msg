# The swarm controller's signed revocation list (RLP, see poi_chain.revocation).
uint64 version
uint8[] data
