"""Gas and timing figures of the decision contracts on py-evm (printed; run with -s to see them).

Times are CPU time of this process (time.process_time), less sensitive to other load
on the machine than wall time.

Bounds are loose: they guard against regressions of an order of magnitude, not exact figures.
"""
import time

import pytest
from eth.vm.spoof import SpoofTransaction

from contract_chain_fixture import ContractChain
from poi_chain.contract import constants as C

FIGURES = {}


def _view_gas(ch, data, sender):
    """Gas a view call would cost as a transaction: intrinsic (21000 + call data) + execution.
    (py-evm's estimate_gas is a coarse heuristic, so measure the computation itself.)"""
    vm = ch.chain.get_vm(ch.head)
    unsigned = vm.create_unsigned_transaction(nonce=vm.state.get_nonce(sender), gas_price=0, gas=10_000_000,
                                              to=ch.contract.address_bytes, value=0, data=data)
    with vm.in_costless_state() as state:
        comp = state.costless_execute_transaction(SpoofTransaction(unsigned, from_=sender))
    assert not comp.is_error
    return unsigned.intrinsic_gas + comp.get_gas_used()


def _record(name, value, unit):
    FIGURES[name] = (value, unit)


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    print("\n--- decision contract figures (py-evm 0.12.1b1 LondonVM, this machine) ---")
    for name, (v, unit) in FIGURES.items():
        print(f"{name:<52} {v:>10.2f} {unit}" if isinstance(v, float) else f"{name:<52} {v:>10} {unit}")


@pytest.mark.parametrize("mode", ["strobel", "native"])
def test_deploy_gas_and_deployed_code(mode):
    ch = ContractChain(mode, n_robots=2, deploy_in_genesis=False)
    m = ch.mine([ch.tx(0, "deploy", gas=2_000_000)])
    comp = m.computations[0]
    assert not comp.is_error
    created = comp.msg.storage_address
    vm = ch.chain.get_vm(ch.head)
    code = vm.state.get_code(created)
    # genesis placement's code; strobel's constructor appends its immutable (the zero controller)
    assert code == ch.artifact.runtime_bytecode + (bytes(32) if mode == "strobel" else b"")
    _record(f"{mode}: deploy tx gas", m.gas_used[0], "gas")
    sizes = f"{len(ch.artifact.bytecode)}/{len(ch.artifact.runtime_bytecode)}"
    _record(f"{mode}: init / runtime code size", sizes, "B")
    assert m.gas_used[0] < 1_500_000
    out = ch.view(ch.contract.counts_calldata(), to=created)
    assert ch.contract.decode_counts(out) == (0, 0)


def test_strobel_gas_and_timing():
    n = 10
    ch = ContractChain("strobel", n_robots=n)
    ch.mine_empty(10)
    m = ch.mine([ch.tx(i, "register", 1 + i % 2) for i in range(n)])
    _record("strobel: register (first robot / later robot)", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    assert max(m.gas_used) < 200_000
    asg = [ch.assignment(i) for i in range(n)]
    def vote(i):
        return ch.tx(i, "vote", asg[i].opinion, 5000 + i, asg[i].stable_block, asg[i].stable_hash)

    m = ch.mine([vote(i) for i in range(n)])
    _record("strobel: first vote of a robot (1st in block / later)", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    times = []
    for _ in range(5):
        raws = [vote(i) for i in range(n)]
        t0 = time.process_time()
        m = ch.mine(raws)
        times.append((time.process_time() - t0) / n)
        assert [ch.contract.decode_code(o) for o in m.outputs()] == [C.OK] * n
    _record("strobel: re-vote (1st in block / later)", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    _record("strobel: block build time per vote tx (10 votes)", min(times) * 1000, "ms")
    assert m.gas_used[1] < 120_000
    # rejected vote (wrong hash): cheap, still mined
    m = ch.mine([ch.tx(0, "vote", asg[0].opinion, 1, asg[0].stable_block, b"\x01" * 32)])
    _record("strobel: rejected vote", m.gas_used[0], "gas")
    # rules: votes were mined in blocks 12..17; views on head 19 run as block 20, stable block 14 (10 votes)
    ch.mine()
    assert ch.head.block_number == 19
    assert ch.contract.decode_one("votes_in_block", ch.view(ch.contract.calldata("votes_in_block", 14))) == n
    for rule, name in ((C.RULE_DMVD, "DMVD"), (C.RULE_DC, "DC"), (C.RULE_DMMD, "DMMD")):
        data = ch.contract.ask_calldata(rule, 5000)
        out, t = ch.timed_view(data, ch.addresses[0])
        _record(f"strobel: ask({name}) view gas as tx", _view_gas(ch, data, ch.addresses[0]), "gas")
        _record(f"strobel: ask({name}) view-call time", t * 1000, "ms")
    m = ch.mine([ch.tx(i, "apply_rule", C.RULE_DMMD, 5000) for i in range(n)])
    _record("strobel: apply_rule(DMMD) tx", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    assert max(m.gas_used) < 200_000
    # DC with the caller's current quality (the rule robots run most in the thesis's sweep)
    m = ch.mine([ch.tx(i, "apply_rule", C.RULE_DC, 5000 + i) for i in range(n)])
    assert {ch.contract.decode_code(o) for o in m.outputs()} <= {C.WHITE, C.BLACK}   # none rejected
    _record("strobel: apply_rule(DC) tx", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    assert max(m.gas_used) < 200_000
    info, t = ch.timed_view(ch.contract.robot_info_calldata(ch.addresses[0]), ch.addresses[0])
    _record("strobel: robot_info view-call time", t * 1000, "ms")


def test_native_gas_and_timing():
    n = 20
    ch = ContractChain("native", n_robots=n)
    m = ch.mine([ch.tx(i, "publish", 1 + i % 2, 1000 * (i % 10)) for i in range(n)])
    _record("native: first publish (1st robot / later)", f"{m.gas_used[0]}/{m.gas_used[1]}", "gas")
    assert max(m.gas_used) < 150_000
    raws = [ch.tx(i, "publish", 2 - i % 2, 500) for i in range(n)]
    t0 = time.process_time()
    m = ch.mine(raws)
    dt = (time.process_time() - t0) / n
    _record("native: republish, colour changes", m.gas_used[1], "gas")
    m = ch.mine([ch.tx(i, "publish", 2 - i % 2, 700) for i in range(n)])
    _record("native: republish, same colour", m.gas_used[1], "gas")
    _record("native: block build time per publish tx (20 tx)", dt * 1000, "ms")
    for rule, name in ((C.RULE_DMVD, "DMVD"), (C.RULE_DC, "DC"), (C.RULE_DMMD, "DMMD")):
        data = ch.contract.ask_calldata(rule)
        out, t = ch.timed_view(data, ch.addresses[3])
        _record(f"native: ask({name}) view gas as tx", _view_gas(ch, data, ch.addresses[3]), "gas")
        _record(f"native: ask({name}) view-call time", t * 1000, "ms")
        assert _view_gas(ch, data, ch.addresses[3]) < 60_000
