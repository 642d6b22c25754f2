"""What the Compare tab shows of a plan: the metrics table and the bar chart.

Pure functions from the API's answers (result documents) to markdown and plotly figures; the session puts them on the page.
"""

from __future__ import annotations

import html
from collections.abc import Sequence

import plotly.graph_objects as go
from plotly.subplots import make_subplots

#: The paper's seven heuristics: checked when a tab opens.
DEFAULT_PLANNERS = ("wrn", "wpn", "astar_c", "astar_rr", "tcmr", "tclv", "rg")
METRIC_COLUMNS = (("reconfigurations", "reconf."), ("length", "length"), ("rotation_deg", "rotation °"),
                  ("time_ms", "time ms"), ("expanded", "expanded"))
#: Colour of the paths of a result that no longer matches the handles (a start or goal in collision).
STALE_COLOUR = (170, 170, 170)


def format_value(value) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:.0f}"
    return str(value)


def rgb(colour: Sequence[int]) -> str:
    return "rgb({}, {}, {})".format(*(int(c) for c in colour[:3]))


def swatch(planner: str, colour: Sequence[int]) -> str:
    """A small square in the planner's path colour (inline HTML, no text: the cell still reads as the planner)."""
    return (f'<span class="planlab-swatch" data-planner="{html.escape(planner)}" aria-hidden="true" '
            f'style="display:inline-block;width:0.85em;height:0.85em;margin-right:0.35em;vertical-align:-0.1em;'
            f'border-radius:2px;background:{rgb(colour)}"></span>')


def metrics_table(results: Sequence[dict], colours: dict[str, tuple], stale: bool = False) -> str:
    """One row per result entry: path colour and planner, found, verified, the metrics."""
    rows = ["| planner | found | verified | " + " | ".join(label for _, label in METRIC_COLUMNS) + " |",
            "|---|---|---|" + "---|" * len(METRIC_COLUMNS)]
    for entry in results:
        metrics = entry.get("metrics") or {}
        query = f" (q{entry['query']})" if entry.get("query") not in (None, 0) else ""
        found = "yes" if entry.get("found") else f"no: {entry.get('reason') or ''}"
        verified = "✓" if entry.get("verified") else "✗ no"
        colour = STALE_COLOUR if stale else colours.get(entry["planner"], STALE_COLOUR)
        name = f'<span style="white-space:nowrap">{swatch(entry["planner"], colour)}{entry["planner"]}{query}</span>'
        rows.append(f"| {name} | {found} | {verified} | "
                    + " | ".join(format_value(metrics.get(key)) for key, _ in METRIC_COLUMNS) + " |")
    return "\n".join(rows)


def metrics_chart(results: Sequence[dict], colours: dict[str, tuple]) -> go.Figure:
    shown = [("reconfigurations", "reconfigurations"), ("length", "length"), ("time_ms", "time (ms)")]
    figure = make_subplots(rows=1, cols=len(shown), subplot_titles=[title for _, title in shown])
    names = [entry["planner"] + (f" q{entry['query']}" if entry.get("query") else "") for entry in results]
    for column, (key, _) in enumerate(shown, start=1):
        figure.add_trace(go.Bar(
            x=names, y=[(entry.get("metrics") or {}).get(key) or 0 for entry in results],
            marker_color=[rgb(colours.get(entry["planner"], (100, 100, 100))) for entry in results],
            showlegend=False), row=1, col=column)
    figure.update_layout(margin=dict(l=20, r=10, t=30, b=20), height=260)
    return figure
