# pragma version ~=0.4.3
# pragma evm-version london
# pragma optimize gas
"""
@title  Decision contract, mode "native" (blockchain-native strategy of the thesis)
@notice Every robot publishes (colour, quality) once per dissemination phase; the
        chain itself disseminates it. The rules read the swarm-wide CURRENT opinions
        of all robots that have published:
          DMMD: majority of all current opinions, the caller's own included (its own is
                in the counters once it has published); a tie keeps the caller's own.
          DMVD: the opinion of a pseudo-random OTHER robot.
          DC:   a pseudo-random OTHER robot; adopt its opinion only if its quality is
                strictly higher than the caller's.
        No stable-block delay and no Byzantine detection in this mode.

Colours: 0 NONE, 1 WHITE, 2 BLACK.  Rules: 1 DMVD, 2 DC, 3 DMMD.
Quality is fixed point: quality * 10**4, in [0, 10000].
publish() never reverts on bad input: it returns code 14 and logs it.

Pseudo-randomness (identical in a view call on top of head H and in a transaction
mined in block H+1, since both see blockhash(H)):
  r = uint256(keccak256(blockhash(block.number - 1) ++ bytes20(robot))) % m
  m = number of other robots (robot_count - 1 if the caller published, else robot_count);
  the r-th robot in publication order, skipping the caller.
"""

NO_COLOUR: constant(uint8) = 0
WHITE: constant(uint8) = 1
BLACK: constant(uint8) = 2

RULE_DMVD: constant(uint8) = 1
RULE_DC: constant(uint8) = 2
RULE_DMMD: constant(uint8) = 3

QUALITY_SCALE: constant(uint256) = 10000

OK: constant(uint8) = 1
REJECT_BAD_INPUT: constant(uint8) = 14

event Published:
    robot: indexed(address)
    code: uint8
    opinion: uint8
    quality: uint256

# per-robot state packed in one slot (one SSTORE per publish):
#   bits 0..7 current colour | bits 8..15 code of the last publish |
#   bits 16..47 quality | bits 48..111 block of the last publish | bits 112..175 publishes
robot_state: HashMap[address, uint256]
robots: public(HashMap[uint256, address])         # publication order
index_of: HashMap[address, uint256]               # position + 1, 0 = never published
robot_count: public(uint256)
# robots currently white in bits 0..127, currently black in bits 128..255
colour_counts: uint256

MASK32: constant(uint256) = (1 << 32) - 1
MASK64: constant(uint256) = (1 << 64) - 1
MASK128: constant(uint256) = (1 << 128) - 1


@internal
@view
def _opinion(robot: address) -> uint8:
    return convert(self.robot_state[robot] & 255, uint8)


@internal
@view
def _quality(robot: address) -> uint256:
    return (self.robot_state[robot] >> 16) & MASK32


@internal
@view
def _outcome(robot: address, rule: uint8) -> uint8:
    own: uint8 = self._opinion(robot)
    if rule == RULE_DMMD:
        cc: uint256 = self.colour_counts
        whites: uint256 = cc & MASK128
        blacks: uint256 = cc >> 128
        if whites > blacks:
            return WHITE
        if blacks > whites:
            return BLACK
        return own
    if rule != RULE_DMVD and rule != RULE_DC:
        return NO_COLOUR
    n: uint256 = self.robot_count
    pos: uint256 = self.index_of[robot]          # 1-based, 0 if not published
    m: uint256 = n
    if pos != 0:
        m = n - 1
    if m == 0:
        return own                                # nobody else to sample
    r: uint256 = convert(keccak256(concat(blockhash(block.number - 1),
                                          convert(robot, bytes20))), uint256) % m
    if pos != 0 and r >= pos - 1:
        r += 1                                    # skip the caller
    other: address = self.robots[r]
    if rule == RULE_DMVD:
        return self._opinion(other)
    if self._quality(other) > self._quality(robot):
        return self._opinion(other)
    return own


@external
def publish(opinion: uint8, quality: uint256) -> uint8:
    """
    @notice Publish (or replace) the caller's current opinion and its quality.
    """
    st: uint256 = self.robot_state[msg.sender]
    if (opinion != WHITE and opinion != BLACK) or quality > QUALITY_SCALE:
        self.robot_state[msg.sender] = (st & ~(convert(255, uint256) << 8)) | (convert(REJECT_BAD_INPUT, uint256) << 8)
        log Published(robot=msg.sender, code=REJECT_BAD_INPUT, opinion=opinion, quality=quality)
        return REJECT_BAD_INPUT
    if self.index_of[msg.sender] == 0:
        self.robots[self.robot_count] = msg.sender
        self.robot_count += 1
        self.index_of[msg.sender] = self.robot_count
    old: uint8 = convert(st & 255, uint8)
    if old != opinion:
        cc: uint256 = self.colour_counts
        if old == WHITE:
            cc -= 1
        elif old == BLACK:
            cc -= 1 << 128
        if opinion == WHITE:
            cc += 1
        else:
            cc += 1 << 128
        self.colour_counts = cc
    count: uint256 = ((st >> 112) & MASK64) + 1
    self.robot_state[msg.sender] = (convert(opinion, uint256) | (convert(OK, uint256) << 8)
                                    | (quality << 16) | (block.number << 48) | (count << 112))
    log Published(robot=msg.sender, code=OK, opinion=opinion, quality=quality)
    return OK


@external
@view
def opinion_of(robot: address) -> uint8:
    return self._opinion(robot)


@external
@view
def quality_of(robot: address) -> uint256:
    return self._quality(robot)


@external
@view
def published_at(robot: address) -> uint256:
    """
    @notice Block number of the robot's last accepted publish (0 = never).
    """
    return (self.robot_state[robot] >> 48) & MASK64


@external
@view
def vote_count(robot: address) -> uint256:
    """
    @notice Accepted publishes of the robot.
    """
    return (self.robot_state[robot] >> 112) & MASK64


@external
@view
def last_code(robot: address) -> uint8:
    return convert((self.robot_state[robot] >> 8) & 255, uint8)


@external
@view
def white_count() -> uint256:
    return self.colour_counts & MASK128


@external
@view
def black_count() -> uint256:
    return self.colour_counts >> 128


@external
@view
def ask(rule: uint8) -> uint8:
    """
    @notice New opinion of the caller under rule (1 DMVD, 2 DC, 3 DMMD); 0 for an
            unknown rule.
    """
    return self._outcome(msg.sender, rule)


@external
@view
def ask_for(robot: address, rule: uint8) -> uint8:
    return self._outcome(robot, rule)


@external
@view
def is_byzantine(robot: address) -> bool:
    """
    @notice Always False: this mode has no Byzantine detection (uniform API).
    """
    return False


@external
@view
def robot_info(robot: address) -> (uint8, uint256, bool, uint256, uint8):
    """
    @notice (current colour, quality, Byzantine flag (always False), publishes,
            code of last publish) -- same layout as mode strobel.
    """
    st: uint256 = self.robot_state[robot]
    return (convert(st & 255, uint8), (st >> 16) & MASK32, False,
            (st >> 112) & MASK64, convert((st >> 8) & 255, uint8))


@external
@view
def counts() -> (uint256, uint256):
    """
    @notice (robots currently white, robots currently black).
    """
    cc: uint256 = self.colour_counts
    return cc & MASK128, cc >> 128
