# Triage of the mutants that survive `make mutation` (tools/mutation.py), matched by file and
# by the mutant's -/+ lines: `killed by <test file>` (a test added for it, named in `why`;
# each was checked by applying the mutant to a copy of the tree) or `equivalent` (no input
# tells it from the original: `why` says why).
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-EXPLORATION = 0

    +EXPLORATION = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants (the phase numbers are RobotState.msg's)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-DISSEMINATION = 1

    +DISSEMINATION = 2'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-DISSEMINATION = 1

    +DISSEMINATION = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        return "PENDING"

    +        return "XXPENDINGXX"'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (repr of PENDING)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-@dataclass(frozen=True)

    +@dataclass(frozen=False)'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (AgentState and HeardOpinion are frozen)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    awaiting_decision: bool = False

    +    awaiting_decision: bool = True'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    awaiting_decision: bool = False

    +    awaiting_decision: bool = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    def __init__(self, rule: str, heard_window: int = 2, heard_keep: str = "latest",

    +    def __init__(self, rule: str, heard_window: int = 3, heard_keep: str = "latest",'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (default window 2)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"unknown rule {rule!r}; expected one of {RULES}")

    +            raise ValueError(f"XXunknown rule {rule!r}; expected one of {RULES}XX")'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        if isinstance(heard_window, bool) or not isinstance(heard_window, int) or heard_window < 0:

    +        if isinstance(heard_window, bool) and not isinstance(heard_window, int) or heard_window < 0:'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value (heard_window='2')
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"heard_window must be an int >= 0, got {heard_window!r}")

    +            raise ValueError(f"XXheard_window must be an int >= 0, got {heard_window!r}XX")'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"heard_keep must be one of {HEARD_KEEP}, got {heard_keep!r}")

    +            raise ValueError(f"XXheard_keep must be one of {HEARD_KEEP}, got {heard_keep!r}XX")'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"dmmd_overflow must be one of {DMMD_OVERFLOW}, got {dmmd_overflow!r}")

    +            raise ValueError(f"XXdmmd_overflow must be one of {DMMD_OVERFLOW}, got {dmmd_overflow!r}XX")'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._keep_first = heard_keep == "first"

    +        self._keep_first = heard_keep == "XXfirstXX"'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._keep_first = heard_keep == "first"

    +        self._keep_first = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._dmmd_keeps_on_overflow = dmmd_overflow == "keep"

    +        self._dmmd_keeps_on_overflow = dmmd_overflow == "XXkeepXX"'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_dmmd_overflow_keep_makes_no_decision_when_more_were_heard_than_the_window
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._dmmd_keeps_on_overflow = dmmd_overflow == "keep"

    +        self._dmmd_keeps_on_overflow = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_dmmd_overflow_keep_makes_no_decision_when_more_were_heard_than_the_window
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self.last_heard: List[HeardOpinion] = []

    +        self.last_heard: List[HeardOpinion] = None'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (last_heard starts empty)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._seq = 0

    +        self._seq = 1'
  verdict: equivalent
  why: the arrival counter only orders packets of one stamp; any start gives the same order
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            self._seq += 1

    +            self._seq = 1'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_two_packets_of_one_sender_and_tick_the_later_heard_counts_or_the_first
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            self._seq += 1

    +            self._seq -= 1'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_two_packets_of_one_sender_and_tick_the_later_heard_counts_or_the_first
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            self._seq += 1

    +            self._seq += 2'
  verdict: equivalent
  why: 'still strictly increasing: the same order of arrival'
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            if old is None or (key < old[0] if self._keep_first else key > old[0]):

    +            if old is None or (key <= old[0] if self._keep_first else key > old[0]):'
  verdict: equivalent
  why: keys carry the arrival counter, so two keys are never equal
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            if old is None or (key < old[0] if self._keep_first else key > old[0]):

    +            if old is None or (key < old[1] if self._keep_first else key > old[0]):'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet (a key compared with a record raises)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            if old is None or (key < old[0] if self._keep_first else key > old[0]):

    +            if old is None or (key < old[0] if self._keep_first else key >= old[0]):'
  verdict: equivalent
  why: keys carry the arrival counter, so two keys are never equal
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        return [v[1] for _s, v in sorted(self._by_sender.items()) if lo <= v[1].stamp_tick <= tick]

    +        return [v[1] for _s, v in sorted(self._by_sender.items()) if lo <= v[1].stamp_tick < tick]'
  verdict: killed by test/epuck_agent/test_agent_decision_contract.py
  why: test_a_packet_stamped_at_the_decision_tick_counts
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-REVOCATION_DOMAIN = b"POI-SWARM/revocations/v2"

    +REVOCATION_DOMAIN = b"XXPOI-SWARM/revocations/v2XX"'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_list_built_by_hand_from_the_documented_format_verifies (the domain tag of the wire format)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_ENTRIES = 4096

    +MAX_ENTRIES = 4097'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_more_entries_than_the_bound_are_refused_in_memory_and_on_the_wire and test_the_byte_bound_is_checked_before_any_parsing (4097 entries, 168 193 bytes refused)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 256

    +MAX_REVOCATION_BYTES = MAX_ENTRIES / 41 + 256'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_largest_list_round_trips_within_the_byte_bound (4096 entries of the largest values fit)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 256

    +MAX_REVOCATION_BYTES = MAX_ENTRIES * 42 + 256'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_byte_bound_is_checked_before_any_parsing (168 193 bytes refused as too long)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 256

    +MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 - 256'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_largest_list_round_trips_within_the_byte_bound and test_the_byte_bound_is_checked_before_any_parsing (168 192 bytes not too long)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 256

    +MAX_REVOCATION_BYTES = MAX_ENTRIES * 41 + 257'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_byte_bound_is_checked_before_any_parsing (168 193 bytes refused as too long)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-_ENTRY_SEDES = List([Binary.fixed_length(20), big_endian_int, big_endian_int], strict=True)

    +_ENTRY_SEDES = List([Binary.fixed_length(20), big_endian_int, big_endian_int], strict=False)'
  verdict: equivalent
  why: the shape guard (check_shape with REVOCATION_SHAPE) runs first and refuses any entry that is not exactly 3 items, so the entry sedes never sees a wrong count, the only thing its strict flag decides
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    strict=True,

    +    strict=False,'
  verdict: equivalent
  why: the shape guard runs first and refuses any list that is not exactly 5 items, so the list sedes never sees a wrong count, the only thing its strict flag decides
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    "revocation list",

    +    "XXrevocation listXX",'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: 'test_the_shape_guard_names_the_part_of_the_list_that_is_wrong (4 fields: ''revocation list has 4 items, expected 5'')'
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    ListOf("revocation entries", Fields("revocation entry", BYTES, BYTES, BYTES), max_len=MAX_ENTRIES),

    +    ListOf("XXrevocation entriesXX", Fields("revocation entry", BYTES, BYTES, BYTES), max_len=MAX_ENTRIES),'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_more_entries_than_the_bound_are_refused_in_memory_and_on_the_wire ('revocation entries has more than 4096 items')
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    ListOf("revocation entries", Fields("revocation entry", BYTES, BYTES, BYTES), max_len=MAX_ENTRIES),

    +    ListOf("revocation entries", Fields("XXrevocation entryXX", BYTES, BYTES, BYTES), max_len=MAX_ENTRIES),'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: 'test_the_shape_guard_names_the_part_of_the_list_that_is_wrong (an entry of 2 fields: ''revocation entry has 2 items, expected 3'')'
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_ITEMS = 6 + 4 * MAX_ENTRIES

    +MAX_REVOCATION_ITEMS = 7 + 4 * MAX_ENTRIES'
  verdict: equivalent
  why: 'the item budget is never what refuses: the shape guard checks an item''s place before it counts it, so a list of the right shape has at most 1 + 5 + 4 * 4096 = 6 + 4 * MAX_ENTRIES items and any further item is refused by its shape first; a larger budget changes nothing'
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-MAX_REVOCATION_ITEMS = 6 + 4 * MAX_ENTRIES

    +MAX_REVOCATION_ITEMS = 6 + 5 * MAX_ENTRIES'
  verdict: equivalent
  why: as for the budget 7 + 4 * MAX_ENTRIES, the shape guard bounds the items at exactly 6 + 4 * MAX_ENTRIES before the budget can, so a larger budget changes nothing
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    return not isinstance(value, bool) and isinstance(value, int) and 0 <= value < UINT64_LIMIT

    +    return not isinstance(value, bool) and isinstance(value, int) and 0 <= value <= UINT64_LIMIT'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong (serial and effective_s 2**64 refused); test_the_largest_serial_and_time_are_accepted
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    return not isinstance(value, bool) and isinstance(value, int) and 0 <= value < UINT64_LIMIT

    +    return not isinstance(value, bool) or isinstance(value, int) and 0 <= value < UINT64_LIMIT'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong (serial -1, '1' refused)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry must be (address, serial[, effective_s]), got {entry!r}") from None

    +            raise ValueError(f"XXrevocation entry must be (address, serial[, effective_s]), got {entry!r}XX") from None'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong (an entry that is not a pair)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        if len(rest) > 1:

    +        if len(rest) > 2:'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong (an entry of 4 fields refused)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry has {2 + len(rest)} fields, at most 3: {entry!r}")

    +            raise ValueError(f"revocation entry has {3 + len(rest)} fields, at most 3: {entry!r}")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong ('has 4 fields, at most 3')
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry has {2 + len(rest)} fields, at most 3: {entry!r}")

    +            raise ValueError(f"revocation entry has {2 - len(rest)} fields, at most 3: {entry!r}")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong ('has 4 fields, at most 3')
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry has {2 + len(rest)} fields, at most 3: {entry!r}")

    +            raise ValueError(f"XXrevocation entry has {2 + len(rest)} fields, at most 3: {entry!r}XX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        effective_s = rest[0] if rest else 0

    +        effective_s = rest[0] if rest else 1'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_an_entry_without_a_time_revokes_from_genesis (revoked from 0)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        if not isinstance(address, (bytes, bytearray)) or len(address) != 20:

    +        if not isinstance(address, (bytes, bytearray)) and len(address) != 20:'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong (a 19-byte address, a 20-character str)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError("revocation entry address must be 20 bytes")

    +            raise ValueError("XXrevocation entry address must be 20 bytesXX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry serial out of range: {serial!r}")

    +            raise ValueError(f"XXrevocation entry serial out of range: {serial!r}XX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError(f"revocation entry effective_s out of range: {effective_s!r}")

    +            raise ValueError(f"XXrevocation entry effective_s out of range: {effective_s!r}XX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_entry_is_refused_naming_what_is_wrong
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    if len(out) > MAX_ENTRIES:

    +    if len(out) >= MAX_ENTRIES:'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_largest_list_round_trips_within_the_byte_bound (exactly 4096 entries are allowed)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        raise ValueError(f"too many revocation entries ({len(out)} > {MAX_ENTRIES})")

    +        raise ValueError(f"XXtoo many revocation entries ({len(out)} > {MAX_ENTRIES})XX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_more_entries_than_the_bound_are_refused_in_memory_and_on_the_wire
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-@dataclass(frozen=True)

    +@dataclass(frozen=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_list_cannot_be_changed_after_it_is_verified (FrozenInstanceError)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _from: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    +    _from: dict = field(default_factory=dict, init=True, repr=False, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (_from is no constructor argument)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _from: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    +    _from: dict = field(default_factory=dict, init=False, repr=True, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_equal_lists_hash_alike_and_repr_shows_version_and_entries
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _from: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    +    _from: dict = field(default_factory=dict, init=False, repr=False, compare=True)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_equal_lists_hash_alike_and_repr_shows_version_and_entries (comparing the dict index makes the list unhashable)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _from: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    +    _from: dict = None'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (and the hash / repr test)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=False)

    +    _robots: frozenset = field(default=frozenset(), init=True, repr=False, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (_robots is no constructor argument)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=False)

    +    _robots: frozenset = field(default=frozenset(), init=False, repr=True, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_equal_lists_hash_alike_and_repr_shows_version_and_entries
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=False)

    +    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=True)'
  verdict: equivalent
  why: '_robots is computed from entries in __post_init__, so lists with equal version and entries have equal _robots: comparing it too gives the same equality, and a frozenset keeps the list hashable'
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _robots: frozenset = field(default=frozenset(), init=False, repr=False, compare=False)

    +    _robots: frozenset = None'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (and the repr test)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    +    _ejects: bool = field(default=True, init=False, repr=False, compare=False)'
  verdict: equivalent
  why: __post_init__ always overwrites _ejects from the entries, so its default is never seen
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    +    _ejects: bool = field(default=False, init=True, repr=False, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (_ejects is no constructor argument)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    +    _ejects: bool = field(default=False, init=False, repr=True, compare=False)'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_equal_lists_hash_alike_and_repr_shows_version_and_entries
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    +    _ejects: bool = field(default=False, init=False, repr=False, compare=True)'
  verdict: equivalent
  why: _ejects is computed from entries in __post_init__, so comparing it too gives the same equality and the same hash
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-    _ejects: bool = field(default=False, init=False, repr=False, compare=False)

    +    _ejects: bool = None'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_only_version_and_entries_are_given_the_indexes_are_derived (and the repr test)
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        if isinstance(self.version, bool) or not isinstance(self.version, int):

    +        if isinstance(self.version, bool) and not isinstance(self.version, int):'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_version_is_refused (True, 1.0 and '1' refused with 'version must be an int')
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise TypeError("version must be an int")

    +            raise TypeError("XXversion must be an intXX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_version_is_refused
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        if not 0 <= self.version < UINT64_LIMIT:

    +        if not 0 <= self.version <= UINT64_LIMIT:'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_version_is_refused (2**64 refused); test_the_largest_version_is_accepted
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-            raise ValueError("version out of range")

    +            raise ValueError("XXversion out of rangeXX")'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_a_bad_version_is_refused
- file: src/poi_chain/poi_chain/revocation.py
  diff: '-        object.__setattr__(self, "_robots", frozenset(a for a, _s, _e in entries))

    +        object.__setattr__(self, "XX_robotsXX", frozenset(a for a, _s, _e in entries))'
  verdict: killed by test/poi_chain/test_revocation_mutants.py
  why: test_the_per_robot_index_knows_every_revoked_robot (has_revocation_for)
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-_EPS = 1e-9

    +_EPS = 2e-09'
  verdict: equivalent
  why: '_EPS only absorbs float rounding of differences such as 0.9 - 0.8 (errors of about 1e-16): 1e-9 and 2e-9
    accept and refuse the same figures, which are counts over at most thousands of runs and times reported to 0.1
    s; no figure of a real comparison lies between 1e-9 and 2e-9 beyond a bound'
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-    return a[0] <= b[1] + _EPS and b[0] <= a[1] + _EPS

    +    return a[0] < b[1] + _EPS and b[0] <= a[1] + _EPS'
  verdict: equivalent
  why: a[0] < b[1] + _EPS and a[0] <= b[1] + _EPS differ only when a[0] is exactly b[1] + 1e-9, which no Wilson
    bound is; touching intervals (a[0] == b[1]) still overlap under both
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-    return a[0] <= b[1] + _EPS and b[0] <= a[1] + _EPS

    +    return a[0] <= b[1] - _EPS and b[0] <= a[1] + _EPS'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: test_touching_intervals_overlap_whichever_is_given_first ((0.4, 0.9) and (0.1, 0.4) share 0.4)
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-    return a[0] <= b[1] + _EPS and b[0] <= a[1] + _EPS

    +    return a[0] <= b[1] + _EPS and b[0] < a[1] + _EPS'
  verdict: equivalent
  why: 'as for the first comparison: b[0] < a[1] + _EPS and b[0] <= a[1] + _EPS differ only at b[0] == a[1] + 1e-9
    exactly'
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-    if ours is None or ref is None or ref <= 0.0:

    +    if ours is None or ref is None or ref < 0.0:'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: test_a_median_ratio_against_a_reference_median_of_zero_is_none_and_of_one_is_ours (a reference median of
    0 s gives no ratio, not a ZeroDivisionError)
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-    if ours is None or ref is None or ref <= 0.0:

    +    if ours is None or ref is None or ref <= 1.0:'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: test_a_median_ratio_against_a_reference_median_of_zero_is_none_and_of_one_is_ours (a reference median of
    1 s gives ours / 1)
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-@dataclass(frozen=True)

    +@dataclass(frozen=False)'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: test_the_agreement_records_cannot_be_changed (CellAgreement, Pooled, PooledAgreement, OrderingCheck and Agreement are frozen; the two mutants have one diff)
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-                   undecided=sum(s.runs - s.consensus_runs for s in summaries),

    +                   undecided=sum(s.runs + s.consensus_runs for s in summaries),'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: 'test_pooled_counts_the_undecided_runs_of_every_cell (7 runs, 4 decided: 3 undecided)'
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-        return self.successes / self.runs if self.runs else 0.0

    +        return self.successes / self.runs if self.runs else 1.0'
  verdict: killed by test/experiment_manager/test_agreement_mutants.py
  why: test_an_empty_pool_has_exit_probability_zero
- file: src/poi_chain/poi_chain/wire.py
  diff: '-DEFAULT_MAX_DEPTH = 8

    +DEFAULT_MAX_DEPTH = 9'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: 'test_the_default_depth_budget_is_exactly_8_lists (9 nested lists refused: ''nested deeper than 8 lists'')'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-DEFAULT_MAX_ITEMS = 32768

    +DEFAULT_MAX_ITEMS = 32769'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: 'test_the_default_item_budget_is_exactly_32768_items (a list of 32768 byte strings is 32769 items: refused)'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    name = "item"

    +    name = "XXitemXX"'
  verdict: equivalent
  why: 'the base Shape''s name is never read: every shape the guard walks sets its own (Bytes has a name field,
    Fields, ListOf and Either take one), and the messages name the enclosing list'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    name = "item"

    +    name = None'
  verdict: equivalent
  why: 'as for ''XXitemXX'': the base Shape''s name is never read'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    accepts_bytes = False

    +    accepts_bytes = None'
  verdict: equivalent
  why: 'None is as false as False: the walk only asks `not child.accepts_bytes`'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-@dataclass(frozen=True)

    +@dataclass(frozen=False)'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_byte_string_shape_cannot_be_changed (the shared BYTES is frozen)
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    name: str = "bytes"

    +    name: str = "XXbytesXX"'
  verdict: equivalent
  why: a Bytes shape's name is read only by its length check, and every Bytes with a length is given a name (address,
    storage key); the nameless BYTES has no length
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    name: str = "bytes"

    +    name: str = None'
  verdict: equivalent
  why: 'as for ''XXbytesXX'': the default name of a Bytes shape is never read'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    embedded: Optional[Callable[[bytes, int, int, "_Budget"], None]] = None

    +    embedded: Optional[Callable[[bytes, int, int, "XX_BudgetXX"], None]] = None'
  verdict: equivalent
  why: a type annotation (postponed by `from __future__ import annotations`), never evaluated
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            raise _ShapeError(f"{self.name} is {end - start} bytes, expected {self.length}", start)

    +            raise _ShapeError(f"XX{self.name} is {end - start} bytes, expected {self.length}XX", start)'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count ('address is 19 bytes, expected 20' word for word)
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        self.name = name

    +        self.name = None'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: 'test_a_block_refusal_names_the_part_and_the_count (''block has 2 items, expected 3'': the Fields name)'
  hunk: 127
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            raise _ShapeError(f"{self.name} has more than {len(self.items)} items")

    +            raise _ShapeError(f"XX{self.name} has more than {len(self.items)} itemsXX")'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count ('block has more than 3 items')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            return f"{self.name} has {count} items, expected {len(self.items)}"

    +            return f"XX{self.name} has {count} items, expected {len(self.items)}XX"'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count ('block has 2 items, expected 3')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        super().__init__("payload", item)

    +        super().__init__("XXpayloadXX", item)'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count and test_a_typed_transaction_of_only_its_type_byte_holds_no_payload
    ('payload has 0 items, expected 1')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            raise _ShapeError("trailing bytes after the payload")

    +            raise _ShapeError("XXtrailing bytes after the payloadXX")'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count and test_the_offset_is_the_first_byte_of_the_item_that_is_wrong
    ('trailing bytes after the payload')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            raise _ShapeError(f"{self.name} has more than {self.max_len} items")

    +            raise _ShapeError(f"XX{self.name} has more than {self.max_len} itemsXX")'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count ('header has more than 16 items', 'uncles has more than
    2 items')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            return f"{self.name} has {count} items, expected at least {self.min_len}"

    +            return f"XX{self.name} has {count} items, expected at least {self.min_len}XX"'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_a_block_refusal_names_the_part_and_the_count ('header has 14 items, expected at least 15')
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        self.name = name

    +        self.name = None'
  verdict: equivalent
  why: 'Either''s name is never read: the guard''s messages name the enclosing list (shape_here), and an Either
    is only ever a child, never the list being walked'
  hunk: 177
- file: src/poi_chain/poi_chain/wire.py
  diff: '-            raise _ShapeError(f"more than {self.max_items} RLP items", offset)

    +            raise _ShapeError(f"XXmore than {self.max_items} RLP itemsXX", offset)'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_the_default_item_budget_is_exactly_32768_items ('more than 32768 RLP items' word for word)
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-AddressLike = Union[str, bytes]

    +AddressLike = None'
  verdict: equivalent
  why: a type alias used only in annotations, which `from __future__ import annotations` never evaluates
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-HashLike = Union[str, bytes]

    +HashLike = None'
  verdict: equivalent
  why: a type alias used only in annotations, never evaluated
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-@functools.lru_cache(maxsize=4096)

    +@functools.lru_cache(maxsize=4097)'
  verdict: equivalent
  why: 'the size of a memo (of checksummed addresses, and of encoded calls: the two mutants have one diff): 4096
    and 4097 entries give the same results'
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-

    -@functools.lru_cache(maxsize=4096)'
  verdict: equivalent
  why: 'without the memo (of checksummed addresses, and of encoded calls: the two mutants have one diff) every
    address is checksummed and every call encoded again: the same result, more work'
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-        raise ValueError("expected a 32-byte hash")

    +        raise ValueError("XXexpected a 32-byte hashXX")'
  verdict: killed by test/poi_chain/test_contract_client_mutants.py
  why: 'test_a_hash_of_the_wrong_length_is_refused_naming_the_length (31 and 33 bytes: ''expected a 32-byte hash'')'
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-    if typ == "address":

    +    if typ == "XXaddressXX":'
  verdict: equivalent
  why: an address argument then reaches eth_abi unnormalised, and eth_abi encodes every spelling _addr takes (checksummed,
    lower-case, without 0x, bytes, bytearray) to the same word; only a malformed address is refused with eth_abi's
    EncodingTypeError instead of ValueError, which no caller tells apart
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-    return to_checksum_address(value) if typ == "address" else value

    +    return to_checksum_address(value) if typ == "XXaddressXX" else value'
  verdict: killed by test/poi_chain/test_contract_client_mutants.py
  why: 'test_a_decoded_address_is_checksummed (eth_abi returns lower case: decode(''controller'') must checksum)'
- file: src/poi_chain/poi_chain/contract/client.py
  diff: '-    return selector + eth_abi.encode(list(inputs), list(values))

    +    return selector - eth_abi.encode(list(inputs), list(values))'
  verdict: equivalent
  why: 'bytes - bytes raises TypeError, which calldata catches to encode the same call data without the memo (its
    path for unhashable arguments): the result is identical'
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) >= 0 and recent_authors[0] == miner else Fraction(0)'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: 'test_the_code_counts_only_the_parent_the_text_sums_every_recent_block (no recent block: offset 0, not an
    IndexError); the test is now in the module''s selection'
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) > 1 and recent_authors[0] == miner else Fraction(0)'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_code_rule_counts_the_parent_even_when_it_is_the_only_recent_block
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) > 0 and recent_authors[1] == miner else Fraction(0)'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: 'test_the_code_counts_only_the_parent_the_text_sums_every_recent_block ([OTHER, ME, ME]: 0)'
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] != miner else Fraction(0)'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: test_the_code_counts_only_the_parent_the_text_sums_every_recent_block
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) > 0 or recent_authors[0] == miner else Fraction(0)'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: test_the_code_counts_only_the_parent_the_text_sums_every_recent_block
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(0)

    +    return Fraction(n) if len(recent_authors) > 0 and recent_authors[0] == miner else Fraction(1)'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: test_the_code_counts_only_the_parent_the_text_sums_every_recent_block (0, not 1, when another robot sealed
    the parent)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return max(1, PRIORITY_BASE - (timestamp - parent_timestamp))

    +    return max(2, PRIORITY_BASE - (timestamp - parent_timestamp))'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_priority_difficulty_is_the_base_less_the_gap_and_at_least_one (a gap of 2**20 s gives 1)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-    return max(1, PRIORITY_BASE - (timestamp - parent_timestamp))

    +    return max(1, PRIORITY_BASE - (timestamp + parent_timestamp))'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_priority_difficulty_is_the_base_less_the_gap_and_at_least_one
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        if self.offset_rule == "thesis_code":

    +        if self.offset_rule == "XXthesis_codeXX":'
  verdict: killed by test/poi_chain/test_poi_offset_rule.py
  why: test_a_pair_in_radio_contact_seals_far_faster_under_the_code_rule (the code rule's offset)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        rounded = math.floor(value) if self.offset_rule == "thesis_code" else math.ceil(value)

    +        rounded = math.floor(value) if self.offset_rule == "XXthesis_codeXX" else math.ceil(value)'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[thesis_code] (floor, not ceil)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        return 1 + det_int(b"poi-noise", self.noise_seed, miner, parent_hash) % self.n

    +        return 2 + det_int(b"poi-noise", self.noise_seed, miner, parent_hash) % self.n'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_noise_is_one_plus_the_seeded_draw_modulo_n (r in 1..n)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        return 1 + det_int(b"poi-noise", self.noise_seed, miner, parent_hash) % self.n

    +        return 1 + det_int(b"XXpoi-noiseXX", self.noise_seed, miner, parent_hash) % self.n'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_noise_is_one_plus_the_seeded_draw_modulo_n (the domain tag b'poi-noise')
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        if self.offset_rule == "thesis_code":

    +        if self.offset_rule != "thesis_code":'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise (each rule's noise range)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            r -= 1  # Go''s rand.Int63n(n): [0, n - 1]

    +            r = 1  # Go''s rand.Int63n(n): [0, n - 1]'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[thesis_code]
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            r -= 1  # Go''s rand.Int63n(n): [0, n - 1]

    +            r += 1  # Go''s rand.Int63n(n): [0, n - 1]'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[thesis_code]
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            r -= 1  # Go''s rand.Int63n(n): [0, n - 1]

    +            r -= 2  # Go''s rand.Int63n(n): [0, n - 1]'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[thesis_code]
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        return self._slot(self.alpha * offset + (1 - self.alpha) * r)

    +        return self._slot(self.alpha * offset + (1 - self.alpha) / r)'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[exact] ((1 - alpha) * r)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        active = {h.coinbase for h in recent if h.timestamp > timestamp - self.active_window_s}

    +        active = {h.coinbase for h in recent if h.timestamp >= timestamp - self.active_window_s}'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_a_signer_is_active_only_if_it_sealed_within_the_window (a block exactly 60 s old makes no signer active)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        if self.offset_rule == "thesis_code":

    +        if self.offset_rule == "XXthesis_codeXX":'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_the_slot_of_each_rule_for_every_noise[thesis_code] (r - 1)
  hunk: 195
- file: src/experiment_manager/experiment_manager/stats/agreement.py
  diff: '-        return abs(self.exit_difference) <= EXIT_TOLERANCE + _EPS

    +        return abs(self.exit_difference) < EXIT_TOLERANCE + _EPS'
  verdict: equivalent
  why: with the 1e-9 slack, < and <= differ only for an exit difference of exactly 0.10 + 1e-9, which no difference
    of two run fractions is; exactly 0.10 (9/10 vs 10/10, tested) passes under both
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-        h = header.hash

    +        h = None'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_identity_refusals_name_the_robots_and_the_block (the refusal names the block's hash)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            raise BadCertificate("genesis names no PoI controller", block_hash=h)

    +            raise BadCertificate("XXgenesis names no PoI controllerXX", block_hash=h)'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_a_genesis_without_controller_refuses_every_poi_block ('genesis names no PoI controller')
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            if (self._expired_cls and isinstance(exc, self._expired_cls)) or "Expired" in reason:

    +            if (self._expired_cls and isinstance(exc, self._expired_cls)) or "XXExpiredXX" in reason:'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_a_verifiers_error_is_an_expiry_when_its_name_says_so[TokenExpired] (an expiry error recognised by its
    name)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            if (self._expired_cls and isinstance(exc, self._expired_cls)) or "Expired" in reason:

    +            if (self._expired_cls and isinstance(exc, self._expired_cls)) and "Expired" in reason:'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_a_verifiers_error_is_an_expiry_when_its_name_says_so[TokenExpired] (name or class, not both)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-                raise ExpiredCertificate(f"{reason}: {exc}", block_hash=h) from None

    +                raise ExpiredCertificate(f"XX{reason}: {exc}XX", block_hash=h) from None'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: 'test_a_verifiers_error_is_an_expiry_when_its_name_says_so[TokenExpired] (''TokenExpired: at 10'')'
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-            raise BadCertificate(f"{reason}: {exc}", block_hash=h) from None

    +            raise BadCertificate(f"XX{reason}: {exc}XX", block_hash=h) from None'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: 'test_a_verifiers_error_is_an_expiry_when_its_name_says_so[TokenBroken] (''TokenBroken: at 10'')'
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-                f"block sealed by 0x{author.hex()} but certificate is for 0x{cert.robot_address.hex()}",

    +                f"XXblock sealed by 0x{author.hex()} but certificate is for 0x{cert.robot_address.hex()}XX",'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_identity_refusals_name_the_robots_and_the_block (sealer and certificate holder named)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-                f"coinbase 0x{header.coinbase.hex()} is not the sealer 0x{author.hex()}", block_hash=h

    +                f"XXcoinbase 0x{header.coinbase.hex()} is not the sealer 0x{author.hex()}XX", block_hash=h'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_identity_refusals_name_the_robots_and_the_block (coinbase and sealer named)
- file: src/poi_chain/poi_chain/engines/poi.py
  diff: '-                f"certificate serial {cert.serial} of 0x{author.hex()} is revoked from "

    +                f"XXcertificate serial {cert.serial} of 0x{author.hex()} is revoked from XX"'
  verdict: killed by test/poi_chain/test_engines_mutants.py
  why: test_a_revoked_certificate_is_refused_naming_serial_list_and_time
- file: src/poi_chain/poi_chain/wire.py
  diff: '-    if pos >= limit:

    +    if pos > limit:'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: 'test_prefixes_at_the_very_end_of_the_bytes_are_refused_not_read_past (block_header_span(b''\xc0''): ''truncated
    item'' at byte 1, where the mutant reads past the end: an IndexError, not a typed refusal)'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        raise _ShapeError("truncated item", pos)

    +        raise _ShapeError("XXtruncated itemXX", pos)'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_prefixes_at_the_very_end_of_the_bytes_are_refused_not_read_past ('truncated item' word for word)
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        if length == 1 and (start >= limit or data[start] < _SHORT_STRING):

    +        if length == 1 and (start > limit or data[start] < _SHORT_STRING):'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: 'test_prefixes_at_the_very_end_of_the_bytes_are_refused_not_read_past (b''\x81'' alone: refused, where the
    mutant reads past the end)'
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        if length == 1 and (start >= limit or data[start] < _SHORT_STRING):

    +        if length == 1 and (start >= limit or data[start] <= _SHORT_STRING):'
  verdict: killed by test/poi_chain/test_wire_mutants.py
  why: test_the_single_byte_0x80_is_a_canonical_one_byte_string (b'\x81\x80' accepted, b'\x81\x7f' refused)
- file: src/poi_chain/poi_chain/wire.py
  diff: '-        is_list = False

    +        is_list = None'
  verdict: equivalent
  why: 'None is as false as False: is_list is only tested for truth (`if is_list`, `if not is_list`)'
