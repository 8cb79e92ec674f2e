"""The leaderboard's learned section: each trained policy against the classical entries.

A learned entry (``residual:PATH``, ``rl:PATH``: manifest ``agent_kind``) covers the arm it was
trained on, so it is not ranked in the main table (which compares entries over every arm). Here
it is compared, **on its own cells** (its arm's references x conditions), with the classical
entries restricted to the same cells:

- its IQM score with the 95 % stratified bootstrap interval (the main table's);
- its probability of improvement over ``smcspo`` and over ``smcspo-ff`` on those cells (each
  with its interval; ``n/a`` without a ``smcspo-ff`` entry);
- its median normalized activity and its failure rate;
- **beyond the classical front**: the classical entries are the ``position-only`` entries that
  are not learned; "the best classical entry there" is, on the learned entry's cells, the one with
  the highest IQM among those whose median activity is at most the learned entry's (if none is
  that quiet, the quietest one). The learned entry is beyond the front when its IQM interval lies
  wholly above that entry's (``low > high``): a higher score at no more activity, with the
  intervals not overlapping.

Everything is seeded with the protocol's bootstrap seed, as the main table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from smcspo_gym.benchmark.score import iqm, probability_of_improvement, stratified_bootstrap

__all__ = ["LEARNED_KINDS", "is_learned", "learned_markdown", "learned_section"]

#: The agent kinds of trained policies.
LEARNED_KINDS = ("residual", "rl")
#: The two classical references a learned entry's probability of improvement is taken against.
REFERENCES = ("smcspo", "smcspo-ff")

Entry = tuple[str, dict[str, Any], list[dict[str, Any]]]
Scorer = Callable[[list[dict[str, Any]]], dict[tuple, list[float]]]


def is_learned(manifest: dict[str, Any]) -> bool:
    """Whether an entry's agent is a trained policy."""
    return manifest.get("agent_kind") in LEARNED_KINDS


def _on(rows: list[dict[str, Any]], cells: set[tuple]) -> list[dict[str, Any]]:
    return [r for r in rows if (r["arm"], r["reference"], r["condition"]) in cells]


def _summary(scores: dict[tuple, list[float]], rows: list, cells: list, proto: Any) -> dict | None:
    """IQM with its interval and median activity on ``cells``, or ``None`` if one is missing."""
    if not cells or any(c not in scores for c in cells):
        return None
    point, low, high = stratified_bootstrap(
        [scores[c] for c in cells], iqm, proto.bootstrap_samples, proto.bootstrap_seed
    )
    activity = [r["metrics"]["activity"] for r in rows if r["metrics"] is not None]
    return {
        "iqm": point,
        "iqm_low": low,
        "iqm_high": high,
        "activity": float(np.median(activity)) if activity else math.nan,
    }


def _front_entry(learned: dict, classical: dict[str, dict]) -> str | None:
    """The best classical entry at no more activity than ``learned`` (else the quietest)."""
    if not classical:
        return None
    quieter = [n for n, c in classical.items() if c["activity"] <= learned["activity"]]
    if quieter:
        return max(quieter, key=lambda n: (classical[n]["iqm"], n))
    return min(classical, key=lambda n: (classical[n]["activity"], n))


def learned_section(entries: list[Entry], score: Scorer, proto: Any) -> list[dict[str, Any]]:
    """One row per learned entry (see the module docstring), in the order of ``entries``.

    Args:
        entries: ``(name, manifest, rows)`` of every entry of the table.
        score: The table's scores of rows per cell (the anchors' scale applied).
        proto: The protocol (bootstrap samples and seed).
    """
    cache: dict[tuple[str, frozenset], dict | None] = {}

    def restricted(name: str, rows: list, cells: list) -> dict | None:
        key = (name, frozenset(cells))
        if key not in cache:
            mine = _on(rows, set(cells))
            cache[key] = _summary(score(mine), mine, cells, proto)
        return cache[key]

    by_agent = {m["agent"]: (n, r) for n, m, r in entries}
    out = []
    for name, manifest, rows in entries:
        if not is_learned(manifest):
            continue
        own = score(rows)
        cells = sorted(own)
        mine = _summary(own, rows, cells, proto)
        if mine is None:
            continue
        row: dict[str, Any] = {"name": name, "agent": manifest["agent"], "arms": manifest["arms"]}
        row |= mine
        row["failure_rate"] = float(np.mean([r["failure"] is not None for r in rows]))
        for spec in REFERENCES:
            found = by_agent.get(spec)
            ref = score(_on(found[1], set(cells))) if found else {}
            paired = [c for c in cells if c in ref]
            poi = (
                probability_of_improvement(
                    [own[c] for c in paired],
                    [ref[c] for c in paired],
                    proto.bootstrap_samples,
                    proto.bootstrap_seed,
                )
                if paired
                else (math.nan,) * 3
            )
            row[f"poi_{spec}"] = poi
        classical = {
            n: summary
            for n, m, r in entries
            if not is_learned(m) and m["information"] == "position-only"
            for summary in [restricted(n, r, cells)]
            if summary is not None
        }
        against = _front_entry(mine, classical)
        row["front_entry"] = against
        row["beyond_front"] = bool(
            against is not None and mine["iqm_low"] > classical[against]["iqm_high"]
        )
        if against is not None:
            row["front_iqm"] = classical[against]["iqm"]
            row["front_activity"] = classical[against]["activity"]
        out.append(row)
    return out


def _fmt(x: float, digits: int = 1) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def _interval(t: tuple[float, float, float], digits: int = 2) -> str:
    return f"{_fmt(t[0], digits)} [{_fmt(t[1], digits)}, {_fmt(t[2], digits)}]"


def learned_markdown(rows: list[dict[str, Any]]) -> list[str]:
    """The learned section's lines (none without learned entries)."""
    if not rows:
        return []
    lines = [
        "",
        "Learned entries, each on its own arm's cells, against the classical entries on the "
        "same cells (beyond the front: a higher IQM interval, not overlapping, than the best "
        "classical entry at no more activity):",
        "",
        "| entry | arm | IQM score [95 % CI] | P(better than SMCSPO) | P(better than smcspo-ff) "
        "| activity (median) | failure rate | beyond the classical front |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        front = "yes" if r["beyond_front"] else "no"
        if r["front_entry"] is not None:
            front += (
                f" (vs {r['front_entry']}: {_fmt(r['front_iqm'])} at {r['front_activity']:.3g})"
            )
        lines.append(
            f"| {r['name']} | {', '.join(r['arms'])} | {_fmt(r['iqm'])} "
            f"[{_fmt(r['iqm_low'])}, {_fmt(r['iqm_high'])}] | {_interval(r['poi_smcspo'])} | "
            f"{_interval(r['poi_smcspo-ff'])} | {r['activity']:.3g} | "
            f"{_fmt(100 * r['failure_rate'])} % | {front} |"
        )
    return lines
