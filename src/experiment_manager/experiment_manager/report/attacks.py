"""Report sections of the attack experiments, drawn when such rows exist.

* ``attack51.png`` + table: Byzantine styles 6 / 9 (selfish mining, with or without a PoI
  certificate): the attackers' share of the canonical blocks against their share of the
  hash power, one line per approach and style (the dotted diagonal: blocks in proportion
  to hash power).
* ``collusion.png`` + table: style 7, the cartel's share of the canonical blocks against
  its size k, one line per approach and signer-limit setting.
* ``sybil.png`` + table: style 8, exit probability with and without the attacker.

Every table says how many runs stand behind each cell. Rows with 0 Byzantine robots in the
same results are the baselines. Column meanings: :mod:`experiment_manager.results.attack_metrics`.
"""
from __future__ import annotations

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple

from experiment_manager.report.plotting import plt
from experiment_manager.spec.keys import APPROACHES

SELFISH_STYLES = (6, 9)
COLLUSION_STYLE = 7
SYBIL_STYLE = 8


def _num(v: Any) -> Optional[float]:
    if v in (None, ""):
        return None
    return float(v)


def _mean(values) -> Optional[float]:
    vals = [v for v in (_num(x) for x in values) if v is not None]
    return sum(vals) / len(vals) if vals else None


def _flipped(rows) -> str:
    """decision_flipped where filled; for baseline rows the same test (consensus on black)."""
    vals = []
    for r in rows:
        v = r.get("decision_flipped")
        if v in (None, ""):
            v = (r.get("consensus") not in (None, "") and int(float(r["consensus"]))
                 and r.get("consensus_opinion") == "black")
        vals.append(bool(int(float(v))) if not isinstance(v, bool) else v)
    return f"{sum(vals)}/{len(vals)}" if vals else "-"


def _count(rows, column) -> str:
    known = [r for r in rows if r.get(column) not in (None, "")]
    return f"{sum(1 for r in known if int(float(r[column])))}/{len(known)}" if known else "-"


def _f(v: Optional[float], digits: int = 2) -> str:
    return "-" if v is None else f"{v:.{digits}f}"


def _style(r) -> int:
    return int(float(r.get("byzantine_style") or 0)) if int(float(r.get("byzantine") or 0)) else 0


def _approach_key(a: str) -> int:
    return APPROACHES.index(a) if a in APPROACHES else len(APPROACHES)


def _group(rows, key) -> Dict[Tuple, List[Mapping[str, Any]]]:
    groups: Dict[Tuple, List[Mapping[str, Any]]] = {}
    for r in rows:
        groups.setdefault(key(r), []).append(r)
    return groups


def _save(fig, path: str) -> str:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _limit(r) -> str:
    v = r.get("signer_limit")
    if v in (None, ""):
        return "-"
    return "on" if int(float(v)) else "off"


def _selfish_section(rows, baselines, out: str) -> Tuple[List[str], List[str]]:
    key = lambda r: (str(r["approach"]), _style(r), _num(r.get("attacker_hash_share")))  # noqa: E731
    groups = _group(rows, key)
    lines = ["| approach | style | attacker_hash_share | runs | attacker_canonical_share | max_reorg_depth "
             "| decision_flipped | consensus | rejected_blocks |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for a in sorted({k[0] for k in groups}, key=_approach_key):
        for style, label in ((0, "none"), (5, "5 (voter only)")):
            base = [r for r in baselines if r["approach"] == a and _style(r) == style]
            if base:
                lines.append(f"| {a} | {label} | - | {len(base)} | - | - | {_flipped(base)} "
                             f"| {_count(base, 'consensus')} "
                             f"| {_f(_mean(r.get('rejected_blocks') for r in base), 1)} |")
        for k in sorted((k for k in groups if k[0] == a), key=lambda k: (k[1], k[2] or 0)):
            g = groups[k]
            depth = [int(float(r["max_reorg_depth"])) for r in g if r.get("max_reorg_depth") not in (None, "")]
            share = _f(k[2]) if k[2] is not None else "any (no hash power)"
            lines.append(f"| {a} | {k[1]} | {share} | {len(g)} "
                         f"| {_f(_mean(r.get('attacker_canonical_share') for r in g))} "
                         f"| {max(depth) if depth else '-'} | {_flipped(g)} | {_count(g, 'consensus')} "
                         f"| {_f(_mean(r.get('rejected_blocks') for r in g), 1)} |")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot([0, 1], [0, 1], ":", color="grey", label="share of blocks = share of hashes")
    series = sorted({(k[0], k[1]) for k in groups}, key=lambda t: (_approach_key(t[0]), t[1]))
    for colour, (a, style) in enumerate(series):
        pts = sorted((k[2], _mean(r.get("attacker_canonical_share") for r in groups[k]))
                     for k in groups if k[0] == a and k[1] == style and k[2] is not None)
        pts = [(x, y) for x, y in pts if y is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", color=f"C{colour % 10}",
                    label=f"{a} style {style}")
        flat = groups.get((a, style, None))  # an engine without hash power: one value for every share
        level = _mean(r.get("attacker_canonical_share") for r in flat) if flat else None
        if level is not None:
            ax.hlines(level, 0, 1, linestyles="--", colors=f"C{colour % 10}", label=f"{a} style {style} (any share)")
    ax.set_xlabel("attacker_hash_share (configured)")
    ax.set_ylabel("attacker_canonical_share (honest chains)")
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("51 % attack: attacker blocks on the honest robots' chains")
    path = _save(fig, os.path.join(out, "attack51.png"))
    md = ["### 51 % attack (styles 6 and 9)\n", "![51 % attack](attack51.png)\n",
          "Style 6: a selfish miner (withheld fork with only its own transactions, released when "
          "longer); style 9: the same under PoI without a controller certificate. decision_flipped "
          "and consensus: runs/runs with a value. max_reorg_depth: the largest over the runs.\n",
          "\n".join(lines) + "\n"]
    return md, [path]


def _collusion_section(rows, baselines, out: str) -> Tuple[List[str], List[str]]:
    key = lambda r: (str(r["approach"]), _limit(r), int(float(r["byzantine"])))  # noqa: E731
    groups = _group(list(rows) + list(baselines), key)
    lines = ["| approach | signer_limit | colluders k | runs | attacker_canonical_share | decision_flipped "
             "| consensus | correct |", "|---|---|---:|---:|---:|---:|---:|---:|"]
    for k in sorted(groups, key=lambda k: (_approach_key(k[0]), k[1], k[2])):
        g = groups[k]
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {len(g)} "
                     f"| {_f(_mean(r.get('attacker_canonical_share') for r in g))} "
                     f"| {_flipped(g)} | {_count(g, 'consensus')} | {_count(g, 'correct')} |")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for a, lim in sorted({(k[0], k[1]) for k in groups}, key=lambda t: (_approach_key(t[0]), t[1])):
        pts = sorted((k[2], _mean(r.get("attacker_canonical_share") for r in groups[k]))
                     for k in groups if k[0] == a and k[1] == lim and k[2] > 0)
        pts = [(x, y) for x, y in pts if y is not None]
        if pts:
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"{a}, signer limit {lim}")
    n = max((int(float(r["robots"])) for r in rows), default=1)
    ks = list(range(1, n // 2 + 2))
    ax.plot(ks, [k / n for k in ks], ":", color="grey", label="k / n")
    ax.set_xlabel("colluding robots k")
    ax.set_ylabel("attacker_canonical_share")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=7)
    ax.set_title("Collusion: the cartel's share of canonical blocks")
    path = _save(fig, os.path.join(out, "collusion.png"))
    md = ["### Collusion (style 7)\n", "![collusion](collusion.png)\n", "\n".join(lines) + "\n"]
    return md, [path]


def _sybil_section(rows, baselines, out: str) -> Tuple[List[str], List[str]]:
    key = lambda r: (str(r["approach"]), int(float(r["byzantine"])))  # noqa: E731
    groups = _group(list(rows) + list(baselines), key)
    # registered_voters: identities in the contract at the end (robots, or more: the Sybil's got in)
    lines = ["| approach | Sybil attackers | runs | decision_flipped | consensus | correct "
             "| registered_voters (mean) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for k in sorted(groups, key=lambda k: (_approach_key(k[0]), k[1])):
        g = groups[k]
        lines.append(f"| {k[0]} | {k[1]} | {len(g)} | {_flipped(g)} | {_count(g, 'consensus')} "
                     f"| {_count(g, 'correct')} | {_f(_mean(r.get('registered_voters') for r in g), 1)} |")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    approaches = sorted({k[0] for k in groups}, key=_approach_key)
    for j, b in enumerate(sorted({k[1] for k in groups})):
        ys = []
        for a in approaches:
            g = groups.get((a, b), [])
            ys.append(sum(1 for r in g if r.get("correct") not in (None, "") and int(float(r["correct"]))) / len(g)
                      if g else 0.0)
        ax.bar([i + 0.4 * j for i in range(len(approaches))], ys, width=0.4,
               label="no attacker" if b == 0 else f"{b} Sybil attacker(s)")
    ax.set_xticks([i + 0.2 for i in range(len(approaches))])
    ax.set_xticklabels(approaches)
    ax.set_ylabel("exit probability (correct / runs)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    ax.set_title("Sybil attacker")
    path = _save(fig, os.path.join(out, "sybil.png"))
    md = ["### Sybil (style 8)\n", "![sybil](sybil.png)\n", "\n".join(lines) + "\n"]
    return md, [path]


def attack_sections(rows: Sequence[Mapping[str, Any]], out: str) -> Tuple[List[str], List[str]]:
    """(Markdown chunks, figure paths) for the attack rows in ``rows``; empty without any."""
    baselines = [r for r in rows if _style(r) in (0, 5)]  # no attacker / the same voter without a chain attack
    md: List[str] = []
    figures: List[str] = []
    for styles, section in ((SELFISH_STYLES, _selfish_section), ((COLLUSION_STYLE,), _collusion_section),
                            ((SYBIL_STYLE,), _sybil_section)):
        mine = [r for r in rows if _style(r) in styles]
        if mine:
            approaches = {r["approach"] for r in mine}  # baselines of the engines this experiment ran
            base = [r for r in baselines if r["approach"] in approaches
                    and (section is _selfish_section or _style(r) == 0)]
            chunk, figs = section(mine, base, out)
            md += chunk
            figures += figs
    if md:
        md.insert(0, "## Attacks\n")
        md.insert(1, "Columns as defined in `experiment_manager.results.attack_metrics`: "
                     "attacker_canonical_share is the attackers' share of an honest robot's final canonical "
                     "blocks (mean over honest robots and runs); decision_flipped = the honest robots reached "
                     "consensus on black, the attackers' colour. Rows with 0 Byzantine robots are the baselines.\n")
    return md, figures


__all__ = ["attack_sections"]
