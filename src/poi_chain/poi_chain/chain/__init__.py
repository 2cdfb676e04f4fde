"""One robot's chain: its own py-evm database, a consensus engine, a mempool.

Blocks and transactions travel as standard Ethereum RLP: a block from any robot decodes with
plain ``rlp.decode(raw, sedes=LondonBlock)``.  Timestamps are simulated seconds handed in as
``now_s``; nothing here reads the wall clock (the stage seconds in :class:`ChainStats` are
statistics only and never feed back into the protocol).

The modules, one concern each (laid out like geth's ``core/``):

- :mod:`.robot_chain`: :class:`RobotChain`, put together from the mixins below;
- :mod:`.evm`: py-evm glue (consensus hook, the LondonVM subclass, transaction checks);
- :mod:`.decode`: strict decoding of received blocks and transactions;
- :mod:`.reader`: state queries and read-only contract calls;
- :mod:`.txpool`: transactions into and out of the mempool;
- :mod:`.produce`: building and sealing this robot's blocks;
- :mod:`.validator`: the numbered steps of importing a received block;
- :mod:`.execution`: executing a received block and comparing it with its header;
- :mod:`.equivocation`: one block per signer and height, and the evidence;
- :mod:`.forkchoice`: persisting a block and choosing the head;
- :mod:`.revocation`: the chain's use of revocation lists;
- :mod:`.results`, :mod:`.stats`: what the chain hands back, and its counters.
"""
from .decode import DEFAULT_MAX_BLOCK_BYTES, DEFAULT_MAX_TX_BYTES, block_hash_of, decode_block
from .evm import EXTRA_DATA_MAX_BYTES
from .reader import ViewCallFailed
from .results import ChainStatus, ImportResult, PendingBlock
from .robot_chain import RobotChain
from .stats import ChainStats

__all__ = [
    "RobotChain",
    "ImportResult",
    "ChainStatus",
    "ChainStats",
    "PendingBlock",
    "ViewCallFailed",
    "EXTRA_DATA_MAX_BYTES",
    "DEFAULT_MAX_BLOCK_BYTES",
    "DEFAULT_MAX_TX_BYTES",
    "decode_block",
    "block_hash_of",
]
