"""The output: the printed table (:func:`format_table`) and the JSON document (:func:`to_json`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from smcspo_gym.bench.config import SCHEMA, BenchResult


def _format_value(value: float) -> str:
    if value >= 1000:
        return f"{value:,.0f}"
    if value >= 10:
        return f"{value:.1f}"
    return f"{value:.2f}"


#: The mark of a ``--quick`` table: its sizes are too small for any figure (ratios above all) to
#: mean anything.
QUICK_NOTE = "tiny loops that check that everything runs; these figures and ratios measure nothing"


def format_table(result: BenchResult) -> str:
    """The machine lines, then one table of every row, then the settings line."""
    m = result.machine
    quick = result.config.quick
    lines = [
        *([f"QUICK RUN (--quick): {QUICK_NOTE}", ""] if quick else []),
        f"CPU: {m['cpu']} ({m['cores']} cores, load average "
        f"{' '.join(map(str, m['load_average'])) or 'n/a'})",
        f"Python {m['python']} | pybullet {m['pybullet']} | numpy {m['numpy']} | "
        f"gymnasium {m['gymnasium']} | {m['platform']}",
        f"smcspo-gym {m['smcspo_gym']}, physics substeps in {m['physics_loop']}",
        "",
    ]
    header = ("#", "measurement", "env", "value", "unit", "ratio", "ratio to", "target")
    body = [
        (
            str(r.section),
            r.label,
            r.env,
            _format_value(r.value),
            r.unit,
            "" if r.ratio is None else f"{r.ratio:.2f}",
            r.ratio_to,
            r.target,
        )
        for r in result.rows
    ]
    widths = [max(len(row[i]) for row in [header, *body]) for i in range(len(header))]
    right = {0, 3, 5}

    def fmt(cells: Sequence[str]) -> str:
        return " | ".join(
            c.rjust(w) if i in right else c.ljust(w) for i, (c, w) in enumerate(zip(cells, widths))
        ).rstrip()

    lines.append(fmt(header))
    lines.append("-+-".join("-" * w for w in widths))
    previous = None
    for row, cells in zip(result.rows, body, strict=True):
        if previous is not None and row.section != previous:
            lines.append("-+-".join("-" * w for w in widths))
        lines.append(fmt(cells))
        previous = row.section
    c = result.config
    lines.append("")
    lines.append(
        f"{c.steps} control steps per loop, best of {c.repeats} repeat(s), resets excluded "
        f"(but for run_episode, which resets); total {result.seconds:.1f} s; load average at "
        f"the end {' '.join(map(str, result.load_at_end)) or 'n/a'}"
    )
    lines.extend(result.notes)
    if quick:
        lines.append(f"QUICK RUN (--quick): {QUICK_NOTE}")
    return "\n".join(lines)


def to_json(result: BenchResult) -> dict[str, Any]:
    """The same figures as :func:`format_table`, as a JSON-ready dict."""
    return {
        "schema": SCHEMA,
        "machine": result.machine,
        "settings": {
            "steps": result.config.steps,
            "repeats": result.config.repeats,
            "env_ids": list(result.config.env_ids),
            "workers": list(result.config.workers),
            "statistic": "best of repeats; resets excluded",
            "quick": result.config.quick,
        },
        "seconds": result.seconds,
        "load_average_at_end": list(result.load_at_end),
        "notes": list(result.notes),
        "rows": [asdict(row) for row in result.rows],
    }
