"""Assertions shared by the chain tests."""
import pytest

from poi_chain import errors as E


def rejects(chain, raw, now_s, rule):
    """Importing ``raw`` fails with the typed error of ``rule``, counted in the chain's status."""
    with pytest.raises(E.BlockRejected) as info:
        chain.import_block(raw, now_s)
    assert info.value.rule == rule, str(info.value)
    status = chain.status()
    # deferrals ("not yet") are counted apart from validation failures
    counts = status.deferred_by_rule if rule in E.DEFERRED_RULES else status.rejected_by_rule
    assert counts.get(rule, 0) >= 1
    return info.value
