"""What the Compare tab shows of a plan: the metrics table, the latency strip, the bar chart; of a benchmark: the
paper's tables and box plots.

Pure functions from the API's answers (the job, its result document, the client's wall
clock) to markdown and plotly figures; the session puts them on the page.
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
#: Colours of the latency strip's phases (each planner's search has its path colour).
PHASE_COLOURS = {"queue": (200, 200, 200), "C-space": (120, 120, 160), "wavefront": (90, 150, 200),
                 "verify": (120, 170, 120), "worker other": (225, 225, 225), "transfer": (240, 200, 120)}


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


def latency_parts(job: dict, result: dict | None, wall_ms: float | None) -> list[tuple[str, float]]:
    """Where one plan's time went, in order: queue, C-space, wavefront, each planner, verify, transfer.

    ``queue`` and ``run`` come from the job's ``timings_ms``; C-space, the goal's per-query
    preparation (``prepare``: its wavefront and link distances) and verification from the result's;
    each planner's search from its entry's ``metrics.time_ms``; ``transfer`` is what the client's wall
    clock adds to the job's own time (requests, the result's download, following the job). The
    worker's time that none of these name is ``worker other``.
    """
    job_timings = job.get("timings_ms") or {}
    timings = {**job_timings, **((result or {}).get("timings_ms") or {})}
    entries = (result or {}).get("results") or []
    parts = [("queue", float(job_timings.get("queued") or 0.0)),
             ("C-space", float(timings.get("cspace") or 0.0)),
             ("wavefront", float(timings.get("prepare", timings.get("wavefront")) or 0.0))]
    searches = [(entry["planner"], float((entry.get("metrics") or {}).get("time_ms") or 0.0)) for entry in entries]
    parts += searches
    verify = timings.get("verify")
    if verify is None:
        verify = sum(float(entry.get("verify_ms") or 0.0) for entry in entries)
    parts.append(("verify", float(verify)))
    run = job_timings.get("run")
    if run is not None:
        named = sum(ms for label, ms in parts if label != "queue")
        parts.append(("worker other", max(0.0, float(run) - named)))
    if wall_ms is not None:
        parts.append(("transfer", max(0.0, float(wall_ms) - float(job_timings.get("queued") or 0.0) - float(run or 0.0))))
    return parts


def latency_strip(strips: Sequence[tuple[dict, dict | None, float | None]], colours: dict[str, tuple]) -> str:
    """One bar per job (``(job, result, wall ms)``): its phases side by side, widths in proportion to their time."""
    if not strips:
        return ""
    lines = ["**Latency** (ms)"]
    for job, result, wall_ms in strips:
        parts = latency_parts(job, result, wall_ms)
        total = sum(ms for _, ms in parts) or 1.0
        cells = []
        for label, ms in parts:
            colour = PHASE_COLOURS.get(label) or colours.get(label, (150, 150, 150))
            width = 100.0 * ms / total
            cells.append(f'<span data-phase="{html.escape(label)}" data-ms="{ms:.3f}" title="{html.escape(label)} '
                         f'{ms:.1f} ms" style="display:inline-block;height:0.7em;width:{width:.2f}%;'
                         f'background:{rgb(colour)}"></span>')
        legend = " · ".join(f"{label} {format_value(round(ms, 1))}" for label, ms in parts)
        planners = ", ".join(entry["planner"] for entry in (result or {}).get("results") or [])
        lines.append(f'<div class="planlab-latency" data-job="{html.escape(job.get("id", ""))}" '
                     f'style="display:flex;width:100%;border:1px solid #ccc">{"".join(cells)}</div>\n\n'
                     f"{planners or job.get('id', '')}: {legend} = **{format_value(round(total, 1))}**")
    return "\n\n".join(lines)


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


def benchmark_tables(report: dict) -> str:
    """The paper's Tables 1 and 2 (reconfigurations and time per planner) as markdown."""
    parts = []
    for key, title in (("reconfigurations", "Table 1 — reconfigurations"), ("time_ms", "Table 2 — time (ms)")):
        table = (report.get("tables") or {}).get(key) or {}
        if not table:
            continue
        lines = [f"**{title}**", "", "| planner | mean | max | min | std |", "|---|---|---|---|---|"]
        for planner, stats in table.items():
            lines.append(f"| {planner} | " + " | ".join(format_value(stats.get(s)) for s in ("mean", "max", "min", "std")) + " |")
        parts.append("\n".join(lines))
    return "\n\n".join(parts) or "The benchmark returned no tables."


def benchmark_boxes(report: dict, colours: dict[str, tuple]) -> go.Figure:
    rows = report.get("rows") or []
    figure = make_subplots(rows=1, cols=2, subplot_titles=["reconfigurations", "time (ms)"])
    planners = list(dict.fromkeys(row["planner"] for row in rows))
    for planner in planners:
        mine = [row for row in rows if row["planner"] == planner and row.get("found", True)]
        colour = f"rgb{tuple(colours.get(planner, (100, 100, 100)))}"
        figure.add_trace(go.Box(y=[row.get("reconfigurations") for row in mine], name=planner, marker_color=colour,
                                showlegend=False), row=1, col=1)
        figure.add_trace(go.Box(y=[row.get("time_ms") for row in mine], name=planner, marker_color=colour,
                                showlegend=False), row=1, col=2)
    figure.update_layout(margin=dict(l=20, r=10, t=30, b=20), height=300)
    return figure
