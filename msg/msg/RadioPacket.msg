# One radio packet between robots. The arena delivers it, range-filtered, one tick after it was sent.
uint8 KIND_OPINION=1
uint8 KIND_TX=2
uint8 KIND_BLOCK=3
uint8 KIND_GET_BLOCKS=4
uint8 KIND_BLOCKS=5

uint32 sender        # robot id of the sender
uint8 kind           # one of KIND_*
uint8[] payload      # opaque bytes (opinion record, RLP transaction, RLP block, ...)
uint64 stamp_tick    # simulated tick at which it was sent
