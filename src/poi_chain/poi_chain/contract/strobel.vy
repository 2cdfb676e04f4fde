# pragma version ~=0.4.3
# pragma evm-version london
# pragma optimize gas
"""
@title  Decision contract, mode "strobel"
@notice Semantics of Strobel, Castello Ferrer & Dorigo (2018), `Byzantine.sol`,
        re-implemented in Vyper for the LondonVM (no PUSH0).

Colours: 0 NONE, 1 WHITE, 2 BLACK.  Rules: 1 DMVD, 2 DC, 3 DMMD (Strobel's numbers).
Quality is fixed point: quality * 10**4, in [0, 10000].

Flow per robot (the robot's schedule, not enforced here):
  register(initial colour) once -- or, on a chain whose genesis gave the contract a
  swarm controller (Proof of Identity), register_certified(initial colour, the fields and
  signature of the robot's controller certificate) -- -> the contract assigns that colour
  for the current stable block (block.number - 6);
  while disseminating: vote(colour, quality, stable_block, stable_hash) -- DMVD and
  DMMD every 5 ticks, DC once per dissemination phase; the (stable_block,
  stable_hash) pair is the one of the robot's current assignment (see assignment());
  at the end of dissemination: apply_rule(rule, quality) with the robot's CURRENT
  quality (Strobel's applyStrategy(rule, opinion, current_quality)) -> the contract
  draws two votes swarm-wide from the votes mined IN the stable block
  (block.number - 6), applies the rule and assigns the result for the current
  stable block.  DC compares the sampled vote's quality with that argument.

Votes never revert on rule violations: vote() returns a code, stores it in
last_code(robot) and logs it in a VoteCast event.

Pseudo-randomness (deterministic, identical in a view call on top of head H and in a
transaction mined in block H+1):
  seed = keccak256(blockhash(S) ++ bytes20(robot))         S = stable block number
  i1   = uint256(keccak256(seed ++ uint256(0))) % n         n = votes mined in block S
  i2   = uint256(keccak256(seed ++ uint256(1))) % n
  pick = uint256(keccak256(seed ++ uint256(2))) % 2         (DMVD / DC take vote i1 or i2)
"""

# ---------------------------------------------------------------- constants
NO_COLOUR: constant(uint8) = 0
WHITE: constant(uint8) = 1
BLACK: constant(uint8) = 2

RULE_DMVD: constant(uint8) = 1
RULE_DC: constant(uint8) = 2
RULE_DMMD: constant(uint8) = 3

BLOCK_DELAY: constant(uint256) = 6      # stable block = block.number - 6
MAX_AGE: constant(uint256) = 25         # vote outdated if block.number - ref >= 25
CONTINGENT: constant(uint256) = 50      # accepted votes per robot per stable block
QUALITY_SCALE: constant(uint256) = 10000

# result codes (8..12 and 13 are Strobel's numbers)
OK: constant(uint8) = 1
REJECT_OUTDATED: constant(uint8) = 8
REJECT_NO_OPINION: constant(uint8) = 9
REJECT_HASH_MISMATCH: constant(uint8) = 10
REJECT_WRONG_COLOUR: constant(uint8) = 11      # flags the robot Byzantine
REJECT_CONTINGENT: constant(uint8) = 12
REJECT_BYZANTINE: constant(uint8) = 13         # robot flagged earlier: ignored
REJECT_BAD_INPUT: constant(uint8) = 14         # colour not 1/2 or quality > 10**4 (vote, apply_rule)
REJECT_ALREADY_REGISTERED: constant(uint8) = 15
REJECT_NOT_REGISTERED: constant(uint8) = 16
REJECT_BAD_RULE: constant(uint8) = 17
REJECT_NOT_CERTIFIED: constant(uint8) = 18     # registration without a valid certificate for the sender

# RLP of the certificate's first two signed fields (poi_chain.certificate): the 24-byte
# domain tag (0x80 + 24 = 0x98) and version 1
CERT_DOMAIN_AND_VERSION_RLP: constant(Bytes[26]) = b"\x98POI-SWARM/certificate/v1\x01"

# ---------------------------------------------------------------- events
event VoteCast:
    robot: indexed(address)
    code: uint8
    opinion: uint8
    quality: uint256
    stable_block: uint256

event OpinionAssigned:
    robot: indexed(address)
    code: uint8
    rule: uint8
    opinion: uint8
    stable_block: uint256
    stable_hash: bytes32

# ---------------------------------------------------------------- storage
# robot -> stable block -> colour assigned by the contract (robotsOpinionPerBlock)
assigned: public(HashMap[address, HashMap[uint256, uint8]])
# last assignment of a robot (askForOpinion): colour | stable block << 8, and its hash
last_assignment: HashMap[address, uint256]
last_assignment_hash: HashMap[address, bytes32]
# robot -> stable block -> accepted votes referencing it
contingent_used: public(HashMap[address, HashMap[uint256, uint256]])
# per-robot statistics packed in one slot (one SSTORE per vote):
#   bits 0..7 last vote code | bit 8 Byzantine | bit 9 registered |
#   bits 16..47 quality of the last accepted vote (reported only: DC compares the
#   quality passed to apply_rule) | bits 48..111 accepted votes |
#   bits 112..175 rejected votes
stats: HashMap[address, uint256]
# block number where the vote was mined -> index -> (quality << 8) | colour
votes: HashMap[uint256, HashMap[uint256, uint256]]
votes_in_block: public(HashMap[uint256, uint256])
# accepted votes: white in bits 0..127, black in bits 128..255
colour_votes: uint256
robot_count: public(uint256)

# The swarm controller whose certificates admit a voter (Proof of Identity: one identity per
# certified robot). empty(address) -- the runtime code placed in genesis without running the
# constructor, as PoW and PoA chains do -- leaves registration open.
controller: public(immutable(address))

FLAG_BYZANTINE: constant(uint256) = 1 << 8
FLAG_REGISTERED: constant(uint256) = 1 << 9
MASK32: constant(uint256) = (1 << 32) - 1
MASK64: constant(uint256) = (1 << 64) - 1
MASK128: constant(uint256) = (1 << 128) - 1


@deploy
def __init__(swarm_controller: address):
    controller = swarm_controller


# ---------------------------------------------------------------- internals
@internal
@view
def _registered(robot: address) -> bool:
    return self.stats[robot] & FLAG_REGISTERED != 0


@internal
@view
def _own(robot: address) -> uint8:
    return convert(self.last_assignment[robot] & 255, uint8)


@internal
@view
def _stable_block() -> uint256:
    if block.number >= BLOCK_DELAY:
        return block.number - BLOCK_DELAY
    return 0


@internal
@view
def _hash_of(n: uint256) -> bytes32:
    # blockhash() reverts outside [number-256, number): answer 0 there instead
    if n >= block.number:
        return empty(bytes32)
    if block.number - n > 256:
        return empty(bytes32)
    return blockhash(n)


@internal
@pure
def _rand(seed: bytes32, i: uint256) -> uint256:
    return convert(keccak256(concat(seed, convert(i, bytes32))), uint256)


@internal
def _assign(robot: address, opinion: uint8) -> (uint256, bytes32):
    s: uint256 = self._stable_block()
    h: bytes32 = self._hash_of(s)
    self.assigned[robot][s] = opinion
    self.last_assignment[robot] = convert(opinion, uint256) | (s << 8)
    self.last_assignment_hash[robot] = h
    return s, h


@internal
@view
def _outcome(robot: address, rule: uint8, quality: uint256) -> uint8:
    # quality: the caller's current quality (fixed point), compared by DC only
    if not self._registered(robot):
        return NO_COLOUR
    if rule != RULE_DMVD and rule != RULE_DC and rule != RULE_DMMD:
        return NO_COLOUR
    if quality > QUALITY_SCALE:
        return NO_COLOUR
    own: uint8 = self._own(robot)
    s: uint256 = self._stable_block()
    n: uint256 = self.votes_in_block[s]
    if n == 0:
        return own          # nothing to sample: keep the current opinion
    seed: bytes32 = keccak256(concat(self._hash_of(s), convert(robot, bytes20)))
    v1: uint256 = self.votes[s][self._rand(seed, 0) % n]
    v2: uint256 = self.votes[s][self._rand(seed, 1) % n]
    c1: uint8 = convert(v1 & 255, uint8)
    c2: uint8 = convert(v2 & 255, uint8)
    if rule == RULE_DMMD:
        whites: uint256 = 0
        blacks: uint256 = 0
        if c1 == WHITE:
            whites += 1
        else:
            blacks += 1
        if c2 == WHITE:
            whites += 1
        else:
            blacks += 1
        if own == WHITE:
            whites += 1
        elif own == BLACK:
            blacks += 1
        if whites > blacks:
            return WHITE
        if blacks > whites:
            return BLACK
        return own
    sampled: uint256 = v1
    if self._rand(seed, 2) % 2 == 1:
        sampled = v2
    if rule == RULE_DMVD:
        return convert(sampled & 255, uint8)
    # DC: adopt the sampled vote only if its quality beats the caller's current one
    if (sampled >> 8) > quality:
        return convert(sampled & 255, uint8)
    return own


@internal
@pure
def _rlp_uint(x: uint256) -> Bytes[33]:
    # RLP of an unsigned integer: minimal big-endian bytes (0 is the empty string)
    if x == 0:
        return b"\x80"
    if x < 128:
        return slice(convert(x, bytes32), 31, 1)
    n: uint256 = 0
    y: uint256 = x
    for i: uint256 in range(32):
        if y == 0:
            break
        n += 1
        y = y >> 8
    return concat(slice(convert(128 + n, bytes32), 31, 1), slice(convert(x, bytes32), 32 - n, n))


@internal
@view
def _certificate_signer(robot: address, serial: uint64, expiry: uint64, v: uint8,
                        r: bytes32, s: bytes32) -> address:
    # The address that signed poi_chain.certificate's digest for (robot, serial, expiry) on
    # this chain: keccak256(RLP([domain, version, chain id, robot, serial, expiry]))
    body: Bytes[160] = concat(CERT_DOMAIN_AND_VERSION_RLP, self._rlp_uint(chain.id), b"\x94",
                              convert(robot, bytes20), self._rlp_uint(convert(serial, uint256)),
                              self._rlp_uint(convert(expiry, uint256)))
    n: uint256 = len(body)
    prefix: Bytes[2] = slice(convert(192 + n, bytes32), 31, 1)
    if n > 55:
        prefix = concat(b"\xf8", slice(convert(n, bytes32), 31, 1))
    return ecrecover(keccak256(concat(prefix, body)), convert(v, uint256) + 27, r, s)


@internal
def _register(robot: address, opinion: uint8) -> uint8:
    code: uint8 = OK
    if opinion != WHITE and opinion != BLACK:
        code = REJECT_BAD_INPUT
    elif self._registered(robot):
        code = REJECT_ALREADY_REGISTERED
    if code != OK:
        log OpinionAssigned(robot=robot, code=code, rule=0, opinion=NO_COLOUR,
                            stable_block=0, stable_hash=empty(bytes32))
        return code
    self.stats[robot] |= FLAG_REGISTERED
    self.robot_count += 1
    s: uint256 = 0
    h: bytes32 = empty(bytes32)
    s, h = self._assign(robot, opinion)
    log OpinionAssigned(robot=robot, code=OK, rule=0, opinion=opinion,
                        stable_block=s, stable_hash=h)
    return OK


# ---------------------------------------------------------------- transactions
@external
def register(opinion: uint8) -> uint8:
    """
    @notice First assignment of a robot (Strobel's registerRobot); once per address. Refused
            (18) when the contract has a controller: then only register_certified admits.
    """
    if controller != empty(address):
        log OpinionAssigned(robot=msg.sender, code=REJECT_NOT_CERTIFIED, rule=0, opinion=NO_COLOUR,
                            stable_block=0, stable_hash=empty(bytes32))
        return REJECT_NOT_CERTIFIED
    return self._register(msg.sender, opinion)


@external
def register_certified(opinion: uint8, serial: uint64, expiry: uint64, v: uint8,
                       r: bytes32, s: bytes32) -> uint8:
    """
    @notice register() for a chain with a controller: (serial, expiry, v, r, s) are the
            fields and signature of the controller's certificate for the SENDER on this
            chain (poi_chain.certificate). 18 unless the contract has a controller, the
            signature recovers to it, v is 0 or 1 and the certificate is unexpired at the
            block's timestamp; then as register(). A key without its own certificate cannot
            register, so a Sybil's fresh identities never vote.
    """
    if (controller == empty(address) or v > 1 or convert(expiry, uint256) <= block.timestamp
            or self._certificate_signer(msg.sender, serial, expiry, v, r, s) != controller):
        log OpinionAssigned(robot=msg.sender, code=REJECT_NOT_CERTIFIED, rule=0, opinion=NO_COLOUR,
                            stable_block=0, stable_hash=empty(bytes32))
        return REJECT_NOT_CERTIFIED
    return self._register(msg.sender, opinion)


@external
def apply_rule(rule: uint8, quality: uint256) -> uint8:
    """
    @notice Apply a decision rule for the caller and record the result as the colour the
            caller must vote from now on (Strobel's applyStrategy). ``quality`` is the
            caller's current quality (0..10**4), the one DC compares against. Returns the
            new colour, 0 when rejected; the event carries the code. Checks in this order:
            16 not registered, 17 unknown rule, 14 quality > 10**4; a rejection changes
            no state.
    """
    code: uint8 = OK
    if not self._registered(msg.sender):
        code = REJECT_NOT_REGISTERED
    elif rule != RULE_DMVD and rule != RULE_DC and rule != RULE_DMMD:
        code = REJECT_BAD_RULE
    elif quality > QUALITY_SCALE:
        code = REJECT_BAD_INPUT
    if code != OK:
        log OpinionAssigned(robot=msg.sender, code=code, rule=rule, opinion=NO_COLOUR,
                            stable_block=0, stable_hash=empty(bytes32))
        return NO_COLOUR
    new: uint8 = self._outcome(msg.sender, rule, quality)
    s: uint256 = 0
    h: bytes32 = empty(bytes32)
    s, h = self._assign(msg.sender, new)
    log OpinionAssigned(robot=msg.sender, code=OK, rule=rule, opinion=new,
                        stable_block=s, stable_hash=h)
    return new


@external
def vote(opinion: uint8, quality: uint256, stable_block: uint256, stable_hash: bytes32) -> uint8:
    """
    @notice Cast one vote. Checks, in this order:
            13 flagged Byzantine earlier (ignored), 14 bad input,
            8 outdated (block.number - stable_block >= 25), 9 no assignment for
            stable_block, 10 stable_hash is not this chain's hash of stable_block,
            11 colour differs from the assignment (flags Byzantine),
            12 contingent of 50 accepted votes for stable_block exhausted; else 1.
    """
    code: uint8 = OK
    st: uint256 = self.stats[msg.sender]
    a: uint8 = self.assigned[msg.sender][stable_block]
    if st & FLAG_BYZANTINE != 0:
        code = REJECT_BYZANTINE
    elif (opinion != WHITE and opinion != BLACK) or quality > QUALITY_SCALE:
        code = REJECT_BAD_INPUT
    elif block.number >= MAX_AGE and stable_block <= block.number - MAX_AGE:
        code = REJECT_OUTDATED
    elif a == NO_COLOUR:
        code = REJECT_NO_OPINION
    elif self._hash_of(stable_block) != stable_hash:
        code = REJECT_HASH_MISMATCH
    elif a != opinion:
        code = REJECT_WRONG_COLOUR
        st |= FLAG_BYZANTINE
    elif self.contingent_used[msg.sender][stable_block] >= CONTINGENT:
        code = REJECT_CONTINGENT

    log VoteCast(robot=msg.sender, code=code, opinion=opinion, quality=quality,
                 stable_block=stable_block)
    st = (st & ~convert(255, uint256)) | convert(code, uint256)
    if code != OK:
        self.stats[msg.sender] = st + (1 << 112)          # rejected votes += 1
        return code

    # accepted: new quality, accepted votes += 1
    st = (st & ~(MASK32 << 16)) | (quality << 16)
    self.stats[msg.sender] = st + (1 << 48)
    i: uint256 = self.votes_in_block[block.number]
    self.votes[block.number][i] = (quality << 8) | convert(opinion, uint256)
    self.votes_in_block[block.number] = i + 1
    self.contingent_used[msg.sender][stable_block] += 1
    if opinion == WHITE:
        self.colour_votes += 1
    else:
        self.colour_votes += 1 << 128
    return OK


# ---------------------------------------------------------------- views
@external
@view
def ask(rule: uint8, quality: uint256) -> uint8:
    """
    @notice What apply_rule(rule, quality) would assign the caller if mined in the next
            block (a view call on top of head H runs as block H+1). 0 if not registered,
            unknown rule or quality > 10**4.
    """
    return self._outcome(msg.sender, rule, quality)


@external
@view
def ask_for(robot: address, rule: uint8, quality: uint256) -> uint8:
    return self._outcome(robot, rule, quality)


@external
@view
def assignment(robot: address) -> (uint8, uint256, bytes32):
    """
    @notice (colour, stable block number, stable block hash) of the robot's last
            assignment: the three values its votes must carry (Strobel's askForOpinion).
    """
    a: uint256 = self.last_assignment[robot]
    return convert(a & 255, uint8), a >> 8, self.last_assignment_hash[robot]


@external
@view
def opinion_of(robot: address) -> uint8:
    return self._own(robot)


@external
@view
def robot_info(robot: address) -> (uint8, uint256, bool, uint256, uint8):
    """
    @notice (assigned colour, quality of last accepted vote, Byzantine flag,
            accepted votes, code of last vote)
    """
    st: uint256 = self.stats[robot]
    return (self._own(robot), (st >> 16) & MASK32,
            st & FLAG_BYZANTINE != 0, (st >> 48) & MASK64, convert(st & 255, uint8))


@external
@view
def registered(robot: address) -> bool:
    return self._registered(robot)


@external
@view
def is_byzantine(robot: address) -> bool:
    return self.stats[robot] & FLAG_BYZANTINE != 0


@external
@view
def vote_count(robot: address) -> uint256:
    """
    @notice Accepted votes of the robot, all stable blocks.
    """
    return (self.stats[robot] >> 48) & MASK64


@external
@view
def rejected_count(robot: address) -> uint256:
    return (self.stats[robot] >> 112) & MASK64


@external
@view
def last_code(robot: address) -> uint8:
    """
    @notice Result code of the robot's last vote (0 = never voted).
    """
    return convert(self.stats[robot] & 255, uint8)


@external
@view
def own_quality(robot: address) -> uint256:
    return (self.stats[robot] >> 16) & MASK32


@external
@view
def stable_block() -> (uint256, bytes32):
    s: uint256 = self._stable_block()
    return s, self._hash_of(s)


@external
@view
def get_vote(block_number: uint256, index: uint256) -> (uint8, uint256):
    v: uint256 = self.votes[block_number][index]
    return convert(v & 255, uint8), v >> 8


@external
@view
def counts() -> (uint256, uint256):
    """
    @notice (accepted white votes, accepted black votes), all blocks.
    """
    return self.colour_votes & MASK128, self.colour_votes >> 128
