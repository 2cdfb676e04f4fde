# Triage of the mutants that survive `make mutation` (tools/mutation.py), matched by file and
# by the mutant's -/+ lines: `killed by <test file>` (a test added for it, named in `why`;
# each was checked by applying the mutant to a copy of the tree) or `equivalent` (no input
# tells it from the original: `why` says why).
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-EXPLORATION = 0

    +EXPLORATION = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants (the phase numbers are RobotState.msg's)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-DISSEMINATION = 1

    +DISSEMINATION = 2'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-DISSEMINATION = 1

    +DISSEMINATION = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_phase_numbers_are_the_robot_state_message_constants
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        return "PENDING"

    +        return "XXPENDINGXX"'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (repr of PENDING)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-@dataclass(frozen=True)

    +@dataclass(frozen=False)'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (AgentState and HeardOpinion are frozen)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    awaiting_decision: bool = False

    +    awaiting_decision: bool = True'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    awaiting_decision: bool = False

    +    awaiting_decision: bool = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-    def __init__(self, rule: str, heard_window: int = 2, heard_keep: str = "latest",

    +    def __init__(self, rule: str, heard_window: int = 3, heard_keep: str = "latest",'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (default window 2)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"unknown rule {rule!r}; expected one of {RULES}")

    +            raise ValueError(f"XXunknown rule {rule!r}; expected one of {RULES}XX")'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        if isinstance(heard_window, bool) or not isinstance(heard_window, int) or heard_window < 0:

    +        if isinstance(heard_window, bool) and not isinstance(heard_window, int) or heard_window < 0:'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value (heard_window='2')
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"heard_window must be an int >= 0, got {heard_window!r}")

    +            raise ValueError(f"XXheard_window must be an int >= 0, got {heard_window!r}XX")'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"heard_keep must be one of {HEARD_KEEP}, got {heard_keep!r}")

    +            raise ValueError(f"XXheard_keep must be one of {HEARD_KEEP}, got {heard_keep!r}XX")'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            raise ValueError(f"dmmd_overflow must be one of {DMMD_OVERFLOW}, got {dmmd_overflow!r}")

    +            raise ValueError(f"XXdmmd_overflow must be one of {DMMD_OVERFLOW}, got {dmmd_overflow!r}XX")'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_bad_settings_are_refused_naming_the_value
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._keep_first = heard_keep == "first"

    +        self._keep_first = heard_keep == "XXfirstXX"'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._keep_first = heard_keep == "first"

    +        self._keep_first = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._dmmd_keeps_on_overflow = dmmd_overflow == "keep"

    +        self._dmmd_keeps_on_overflow = dmmd_overflow == "XXkeepXX"'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_dmmd_overflow_keep_makes_no_decision_when_more_were_heard_than_the_window
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._dmmd_keeps_on_overflow = dmmd_overflow == "keep"

    +        self._dmmd_keeps_on_overflow = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_dmmd_overflow_keep_makes_no_decision_when_more_were_heard_than_the_window
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self.last_heard: List[HeardOpinion] = []

    +        self.last_heard: List[HeardOpinion] = None'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_records_are_immutable_and_defaults_hold (last_heard starts empty)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        self._seq = 0

    +        self._seq = 1'
  verdict: equivalent
  why: the arrival counter only orders packets of one stamp; any start gives the same order
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            self._seq += 1

    +            self._seq = 1'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_two_packets_of_one_sender_and_tick_the_later_heard_counts_or_the_first
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            self._seq += 1

    +            self._seq -= 1'
  verdict: killed by test/test_agent_decision_contract.py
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
  verdict: killed by test/test_agent_decision_contract.py
  why: test_heard_keep_first_keeps_a_senders_earliest_packet (a key compared with a record raises)
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-            if old is None or (key < old[0] if self._keep_first else key > old[0]):

    +            if old is None or (key < old[0] if self._keep_first else key >= old[0]):'
  verdict: equivalent
  why: keys carry the arrival counter, so two keys are never equal
- file: src/epuck_agent/epuck_agent/decision.py
  diff: '-        return [v[1] for _s, v in sorted(self._by_sender.items()) if lo <= v[1].stamp_tick <= tick]

    +        return [v[1] for _s, v in sorted(self._by_sender.items()) if lo <= v[1].stamp_tick < tick]'
  verdict: killed by test/test_agent_decision_contract.py
  why: test_a_packet_stamped_at_the_decision_tick_counts
