"""Wilson intervals, median/IQR and per-setting summaries."""
import math

import pytest

from experiment_manager.stats.summary import format_summary_table, median_iqr, summarize, wilson_interval


@pytest.mark.parametrize("k,n,lo,hi", [
    (0, 10, 0.0, 0.2775328),
    (5, 10, 0.2365931, 0.7634069),
    (8, 10, 0.4901625, 0.9433178),
    (10, 10, 0.7224672, 1.0),
    (1, 20, 0.0088814, 0.2361311),
    (50, 100, 0.4038315, 0.5961685),
])
def test_wilson_known_values(k, n, lo, hi):
    # reference values: R binom::binom.wilson / statsmodels proportion_confint(method="wilson")
    got = wilson_interval(k, n)
    assert got[0] == pytest.approx(lo, abs=1e-6)
    assert got[1] == pytest.approx(hi, abs=1e-6)


def test_wilson_closed_form_and_edges():
    z = 1.959963984540054
    k, n = 7, 13
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert wilson_interval(k, n) == pytest.approx((centre - half, centre + half))
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo99, hi99 = wilson_interval(5, 10, 0.99)
    lo95, hi95 = wilson_interval(5, 10)
    assert lo99 < lo95 and hi99 > hi95
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_median_iqr():
    assert median_iqr([]) == (None, None, None)
    assert median_iqr([5]) == (5.0, 5.0, 5.0)
    med, q1, q3 = median_iqr([1, 2, 3, 4, 5, 6, 7, 8])
    assert (med, q1, q3) == (4.5, 2.75, 6.25)  # R's default quantile type 7


def row(approach, rule, d, correct, t, consensus=None, byz=0, style=5, robots=10):
    return {"approach": approach, "rule": rule, "difficulty": d, "byzantine": byz,
            "byzantine_style": style, "robots": robots,
            "consensus": correct if consensus is None else consensus, "correct": correct,
            "consensus_time_s": t}


def test_summarize_crafted_rows():
    rows = [row("poi", "dc", 0.52, 1, 100.0), row("poi", "dc", 0.52, 1, 300.0),
            row("poi", "dc", 0.52, 0, 50.0, consensus=1),   # wrong consensus: time ignored
            row("poi", "dc", 0.52, 0, None, consensus=0),    # timed out
            row("classical", "dc", 0.52, 1, 10.0), row("classical", "dc", 0.52, 1, 30.0),
            row("classical", "dmmd", 0.92, "0", "", consensus="0"),  # strings from a CSV
            row("classical", "dc", 0.52, "1", "20.0"),
            row("pow", "dc", 0.52, 1, 100.0, byz=2), row("pow", "dc", 0.52, 1, 100.0, byz=0,
                                                        style=1)]
    s = summarize(rows)
    keys = [x.key for x in s]
    # canonical order: approach (classical, pow, poi, poa), rule (dmvd, dc, dmmd), byzantines
    assert keys == [("classical", "dc", 0.52, 0, 0, 10), ("classical", "dmmd", 0.92, 0, 0, 10),
                    ("pow", "dc", 0.52, 0, 0, 10), ("pow", "dc", 0.52, 2, 5, 10),
                    ("poi", "dc", 0.52, 0, 0, 10)]
    poi = s[-1]
    assert (poi.runs, poi.successes, poi.consensus_runs) == (4, 2, 3)
    assert poi.exit_probability == 0.5
    assert (poi.ci_low, poi.ci_high) == pytest.approx(wilson_interval(2, 4))
    assert poi.median_time_s == 200.0 and poi.q1_time_s == 150.0 and poi.q3_time_s == 250.0
    assert poi.mean_time_s == 200.0 and poi.times_s == (100.0, 300.0)
    classical_dc = s[0]
    assert classical_dc.runs == 3 and classical_dc.successes == 3
    assert classical_dc.median_time_s == 20.0
    failed = s[1]
    assert failed.successes == 0 and failed.median_time_s is None and failed.iqr_s is None
    text = format_summary_table(s)
    lines = text.splitlines()
    assert len(lines) == 2 + len(s)
    assert len({len(line) for line in lines[:2]}) == 1  # header and rule line aligned
    assert "0.50" in text and "poi" in text and "200.0" in text
