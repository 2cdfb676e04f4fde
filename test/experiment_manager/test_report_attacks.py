"""The attack sections of the report and the attack columns of a row (no ROS)."""
from __future__ import annotations

from types import SimpleNamespace

from experiment_manager.report.attacks import attack_sections
from experiment_manager.results.attack_metrics import attack_columns
from experiment_manager.run.outcome import ChainFigures, RunOutcome
from experiment_manager.run.plan import attacker_budget, plan_run
from experiment_manager.spec.grid import expand_grid
from experiment_manager.spec.load import load_sweep


def _row(approach, byz, style, share=None, canonical=None, depth=None, flipped=None, consensus=1,
         opinion="white", limit=None):
    return {"run_id": f"{approach}-{byz}-{style}-{share}-{limit}", "approach": approach, "robots": 6, "byzantine": byz,
            "byzantine_style": style, "attacker_hash_share": share, "attacker_canonical_share": canonical,
            "max_reorg_depth": depth, "decision_flipped": flipped, "consensus": consensus,
            "consensus_opinion": opinion, "correct": int(consensus and opinion == "white"),
            "rejected_blocks": 0, "signer_limit": limit}


def test_no_attack_rows_no_attack_section(tmp_path):
    md, figures = attack_sections([_row("pow", 0, 5), _row("pow", 2, 5)], str(tmp_path))
    assert md == [] and figures == []


def test_attack_sections_tabulate_the_measured_rows(tmp_path):
    rows = [_row("pow", 0, 6), _row("pow", 1, 5, opinion="black"),
            _row("pow", 1, 6, 0.8, 0.9, 8, True, opinion="black"), _row("pow", 1, 6, 0.8, 0.7, 3, False),
            _row("poi", 1, 9, None, 0.0, 0, False),
            _row("poi", 2, 7, canonical=0.25, flipped=False, limit=1), _row("poi", 2, 7, canonical=0.6, flipped=True,
                                                                              limit=0, opinion="black"),
            _row("classical", 1, 8, flipped=False)]
    md, figures = attack_sections(rows, str(tmp_path))
    text = "\n".join(md)
    assert "| pow | 6 | 0.80 | 2 | 0.80 | 8 | 1/2 | 2/2 | 0.0 |" in text  # mean share, deepest re-org
    assert "| pow | 5 (voter only) | - | 1 | - | - | 1/1 |" in text  # the same voter, no chain attack
    assert "| poi | 9 | any (no hash power) | 1 | 0.00 | 0 | 0/1 |" in text
    assert "| poi | on | 2 | 1 | 0.25 | 0/1 |" in text and "| poi | off | 2 | 1 | 0.60 | 1/1 |" in text
    assert "| classical | 1 | 1 | 0/1 |" in text
    assert sorted(p.rsplit("/", 1)[-1] for p in figures) == ["attack51.png", "collusion.png", "sybil.png"]
    assert all((tmp_path / p.rsplit("/", 1)[-1]).stat().st_size > 0 for p in figures)


def test_attacker_budget_gives_the_configured_share():
    for share, attackers in ((0.3, 1), (0.5, 2), (0.8, 1)):
        a = attacker_budget(share, attackers, 6, 40, True)
        total_attack = a * attackers
        assert abs(total_attack / (total_attack + (6 - attackers) * 40) - share) < 0.01
    assert attacker_budget(0.8, 1, 6, 40, False) == 40


def test_attack_columns_from_plan_and_outcome():
    spec = load_sweep(None, {"robots": 6, "approach": ["pow"], "byzantine": [1], "byzantine_style": [6],
                             "attacker_hash_share": [0.5], "repetitions": 1, "chain": {"hash_budget": 40}})
    run = expand_grid(spec)[0]
    plan = plan_run(run)
    (attacker,) = plan.byzantine_ids
    assert plan.robots[attacker]["initial_opinion"] == 1 and plan.robots[attacker]["chain_coalition"] == [attacker]
    by_robot = tuple(3 if i == attacker else 1 for i in range(6))  # 3 of 8 canonical blocks
    chains = {i: ChainFigures(height=8, max_reorg_depth=i, canonical_by_robot=by_robot) for i in range(6)}
    outcome = RunOutcome(end_tick=10, time_s=1.0, consensus=True, opinion=1, reason="consensus", final_white=0,
                         final_black=5, wall_s=1.0, chains=chains)
    cols = attack_columns(run, plan, outcome)
    assert cols["attacker_hash_share"] == 0.5
    assert cols["attacker_canonical_share"] == round(3 / 8, 4)
    assert cols["max_reorg_depth"] == max(i for i in range(6) if i != attacker)  # honest robots only
    assert cols["decision_flipped"] is True
    honest_run = SimpleNamespace(byzantine=0, byzantine_style=6)
    assert set(attack_columns(honest_run, plan, outcome).values()) == {None}


def test_the_sybil_table_shows_how_many_identities_registered(tmp_path):
    rows = [dict(_row("poi", 1, 8, flipped=False), run_id="a", registered_voters=6.0),
            dict(_row("poi", 1, 8, flipped=True, opinion="black"), run_id="b", registered_voters=6.0),
            dict(_row("pow", 1, 8, flipped=True, opinion="black"), run_id="c", registered_voters=11.0),
            dict(_row("pow", 0, 0), run_id="d", registered_voters=6.0),
            dict(_row("pow", 1, 8, flipped=False), run_id="e", registered_voters=None)]  # a row from before the column
    text = "\n".join(attack_sections(rows, str(tmp_path))[0])
    assert "| poi | 1 | 2 | 1/2 | 2/2 | 1/2 | 6.0 |" in text
    assert "| pow | 0 | 1 | 0/1 | 1/1 | 1/1 | 6.0 |" in text
    assert "| pow | 1 | 2 | 1/2 | 2/2 | 1/2 | 11.0 |" in text


def test_the_attack51_grid_has_a_hash_share_axis_for_pow_only():
    spec = load_sweep(None, {"robots": 6, "approach": ["pow", "poi", "poa"], "byzantine": [0, 1],
                             "byzantine_style": [5, 6, 9], "attacker_hash_share": [0.3, 0.5, 0.8],
                             "repetitions": 1})
    grid = expand_grid(spec)
    shares = {(r.approach, r.byzantine_style): sorted({r.attacker_hash_share for r in grid
                                                       if r.approach == a and r.byzantine_style == s and r.byzantine})
              for a in ("pow", "poi", "poa") for s in (6, 9) for r in grid if r.approach == a}
    assert shares[("pow", 6)] == shares[("pow", 9)] == [0.3, 0.5, 0.8]
    assert shares[("poi", 6)] == shares[("poi", 9)] == shares[("poa", 6)] == [None]
    # baseline (0), voter only (5), the two attack styles: 1 + 1 + 3 + 3 runs under PoW, 4 elsewhere
    assert [sum(r.approach == a for r in grid) for a in ("pow", "poi", "poa")] == [8, 4, 4]
