"""Numbers shared by the contracts and their callers (stdlib only).

Must agree with the constants at the top of ``strobel.vy`` / ``native.vy`` / ``economy.vy``.
"""

#: The decision contract lives in genesis state at this fixed address (both modes; one
#: chain runs one mode). Same value as ``poi_chain.genesis.DECISION_CONTRACT_ADDRESS``
#: (the GenesisConfig default), checked by test_contract_integration.py.
DECISION_CONTRACT_ADDRESS = "0x00000000000000000000000000000000000D3c15"
DECISION_CONTRACT_ADDRESS_BYTES = bytes.fromhex(DECISION_CONTRACT_ADDRESS[2:])

# colours (Strobel's enum Color {NONE, WHITE, BLACK})
NO_COLOUR = 0
WHITE = 1
BLACK = 2

# decision rules (Strobel's numbering in applyStrategy)
RULE_DMVD = 1
RULE_DC = 2
RULE_DMMD = 3
RULES = {"dmvd": RULE_DMVD, "dc": RULE_DC, "dmmd": RULE_DMMD}

# quality is fixed point: round(quality * 10**4), 0..10000
QUALITY_SCALE = 10_000

# mode strobel parameters
BLOCK_DELAY = 6          # stable block = block.number - 6
MAX_AGE = 25             # a vote is outdated when block.number - its stable block >= 25
CONTINGENT = 50          # accepted votes per robot per stable block
VOTE_PERIOD_TICKS = 5    # robot schedule (not enforced): DMVD/DMMD vote every 5 ticks
                         # while disseminating; DC votes once per dissemination phase

# result codes (1 and 8..13 are the numbers of Strobel's Byzantine.sol)
OK = 1
REJECT_OUTDATED = 8
REJECT_NO_OPINION = 9
REJECT_HASH_MISMATCH = 10
REJECT_WRONG_COLOUR = 11          # this vote exposed the robot: flagged Byzantine
REJECT_CONTINGENT = 12
REJECT_BYZANTINE = 13             # robot flagged earlier: vote ignored
REJECT_BAD_INPUT = 14             # colour not WHITE/BLACK or quality > QUALITY_SCALE (vote, apply_rule)
REJECT_ALREADY_REGISTERED = 15    # register() called twice
REJECT_NOT_REGISTERED = 16        # apply_rule() before register()
REJECT_BAD_RULE = 17              # apply_rule() with a rule not in 1..3
REJECT_NOT_CERTIFIED = 18         # strobel with a controller: register without a valid certificate for the sender

CODE_NAMES = {
    OK: "accepted",
    REJECT_OUTDATED: "outdated",
    REJECT_NO_OPINION: "no_opinion",
    REJECT_HASH_MISMATCH: "hash_mismatch",
    REJECT_WRONG_COLOUR: "wrong_colour_byzantine",
    REJECT_CONTINGENT: "contingent_exhausted",
    REJECT_BYZANTINE: "ignored_byzantine",
    REJECT_BAD_INPUT: "bad_input",
    REJECT_ALREADY_REGISTERED: "already_registered",
    REJECT_NOT_REGISTERED: "not_registered",
    REJECT_BAD_RULE: "bad_rule",
    REJECT_NOT_CERTIFIED: "not_certified",
}


# mode economy (Strobel, Pacheco & Dorigo 2023's token economy; its constructor arguments are
# economy.EconomyParams)
ESTIMATE_SCALE = 10_000_000   # estimate fixed point: Strobel's controller sends int(estimate * 1e7)
ECONOMY_MAX_ROBOTS = 1024     # robots, and submissions per round
ECONOMY_MAX_UBI_STEPS = 64    # bound of the basic income's step table


def estimate_to_fixed(share: float) -> int:
    """White share in [0, 1] -> the economy's estimate integer in [0, ESTIMATE_SCALE] (rounded, clamped)."""
    e = int(round(float(share) * ESTIMATE_SCALE))
    return max(0, min(ESTIMATE_SCALE, e))


def quality_to_fixed(quality: float) -> int:
    """Quality in [0, 1] -> contract integer in [0, QUALITY_SCALE] (rounded, clamped)."""
    q = int(round(float(quality) * QUALITY_SCALE))
    return max(0, min(QUALITY_SCALE, q))


def fixed_to_quality(value: int) -> float:
    return value / QUALITY_SCALE
