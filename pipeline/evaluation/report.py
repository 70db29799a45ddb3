"""The evaluation as a page a person reads: every table, our numbers beside the paper's.

INPUT: the dict of :func:`pipeline.evaluation.tables.build` (``kinefit eval sim``) and,
optionally, the JSON of ``kinefit eval uiprmd --json`` (the real-data section). OUTPUT: a
folder with ``index.html``, ``sim.json`` (the input, to compare runs), ``uiprmd.json``
when given, and ``plots/*.png`` when matplotlib is installed; without it the page has the
tables and says the plots are missing. The page is static (no scripts, inline CSS), so it
opens from disk as well as from the server.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

from pipeline.evaluation.plots import write_plots

PLOTS_AFTER = {
    "recognition_by_distance": ("recognition_distance", "mpjpe_distance"),
    "recognition_by_yaw": ("recognition_yaw", "mpjpe_yaw"),
}
UIPRMD_ROWS = (  # key, label, paper-baseline key, goal (README, "Coach")
    ("recognition_correct", "recognition, correct reps", "paper_recognition_correct", 0.98),
    ("recognition_all", "recognition, all reps", "paper_recognition_all", 0.95),
    ("recognition_all_with_errors", "recognition, all reps, error examples enrolled", None, 0.97),
    (
        "correct_vs_incorrect",
        "correct vs incorrect, correct references only",
        "paper_correct_vs_incorrect",
        0.80,
    ),
    (
        "correct_vs_incorrect_with_errors",
        "correct vs incorrect, error examples enrolled",
        None,
        0.90,
    ),
    ("rep_count_exact", "joined 10-rep streams counted exactly", None, 0.95),
)
STYLE = """
body{font:14px/1.45 system-ui,sans-serif;margin:0;background:#0f172a;color:#e2e8f0}
main{max-width:1180px;margin:0 auto;padding:24px}
h1{font-size:24px;margin:0 0 4px}h2{font-size:18px;margin:32px 0 6px;color:#7dd3fc}
a{color:#7dd3fc}.muted{color:#94a3b8}.note{color:#cbd5e1;max-width:960px}
.caveat{border-left:4px solid #fbbf24;background:#1e293b;padding:10px 14px;margin:14px 0}
table{border-collapse:collapse;margin:8px 0;font-variant-numeric:tabular-nums}
th,td{border-bottom:1px solid #334155;padding:4px 9px;text-align:right;vertical-align:top}
th{color:#94a3b8;font-weight:600;font-size:12px}td.text,th.text{text-align:left}
td:not(.text){white-space:nowrap}.wide{overflow-x:auto}
td.paper,th.paper{color:#fbbf24}td.ours{color:#34d399;font-weight:600}
td.yes{color:#34d399}td.no{color:#f87171}img{max-width:100%;background:#fff;margin:6px 0}
.plots{display:grid;grid-template-columns:repeat(auto-fit,minmax(420px,1fr));gap:10px}
pre{white-space:pre-wrap;background:#1e293b;padding:10px 14px;color:#cbd5e1}
"""


def fmt(value, kind: str) -> str:
    """A table cell as text; None and NaN are a dash."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    if kind == "text":
        return str(value)
    if kind == "bool":
        return "yes" if value else "no"
    if kind == "pct":
        return f"{100 * value:.1f} %"
    if kind == "int":
        return f"{int(value)}"
    if kind == "mm":
        return f"{value:.1f}"
    if kind == "ms":
        return f"{value:.2f}"
    if kind == "s":
        return f"{value:.3f}"
    if kind == "ratio":
        return f"{value:.2f}"
    return f"{value:.3g}"


def _cell_class(column: dict, value) -> str:
    classes = ["text"] if column["format"] == "text" else []
    if column["key"].startswith("paper_"):  # reported by the paper (not our "paper" rows)
        classes.append("paper")
    if column["key"] == "kinefit" or column["key"].endswith("_kinefit"):
        classes.append("ours")
    if column["format"] == "bool" and value is not None:
        classes.append("yes" if value else "no")
    return " ".join(classes)


def render_table(table: dict) -> str:
    """A table dict (see :mod:`pipeline.evaluation.tables`) as HTML."""
    columns = table["columns"]
    head = "".join(
        f'<th class="{_cell_class(c, None)}">{html.escape(c["label"])}</th>' for c in columns
    )
    rows = []
    for row in table["rows"]:
        cells = []
        for c in columns:
            value = row.get(c["key"])
            kind = row.get("format", "num") if c["format"] == "row" else c["format"]
            cells.append(
                f'<td class="{_cell_class(c, value)}">{html.escape(fmt(value, kind))}</td>'
            )
        rows.append("<tr>" + "".join(cells) + "</tr>")
    return (
        f'<h2 id="{html.escape(table["title"].lower().replace(" ", "-"))}">'
        f"{html.escape(table['title'])}</h2>"
        f'<p class="note">{html.escape(table["note"])}</p>'
        f'<div class="wide"><table><thead><tr>{head}</tr></thead>'
        f"<tbody>{''.join(rows)}</tbody></table></div>"
    )


def uiprmd_table(data: dict) -> dict:
    """The real-data figures of ``kinefit eval uiprmd --json`` as a table dict."""
    rows = [
        {
            "figure": label,
            "paper_baseline": data.get(paper_key) if paper_key else None,
            "kinefit": data.get(key),
            "goal": goal,
            "met": None if data.get(key) is None else data[key] >= goal,
        }
        for key, label, paper_key, goal in UIPRMD_ROWS
    ]
    note = (
        f"Real Kinect v2 data: UI-PRMD, leave-one-subject-out over {data.get('folds', '?')} "
        f"subjects, {data.get('reps', '?')} reps; the paper-faithful baseline (joint angles, "
        "per-channel DTW, 1-NN, one global λ) measured in the same run. Largest rep miscount: "
        f"{data.get('rep_count_max_off', '–')}."
        + (
            " The templates were enrolled without their subjects (`--unnamed`): the coach"
            " inferred the persons."
            if data.get("subjects_named") is False
            else ""
        )
    )
    columns = [
        {"key": "figure", "label": "figure", "format": "text"},
        {"key": "paper_baseline", "label": "paper baseline", "format": "pct"},
        {"key": "kinefit", "label": "Kinefit", "format": "pct"},
        {"key": "goal", "label": "goal", "format": "pct"},
        {"key": "met", "label": "met", "format": "bool"},
    ]
    return {"title": "Real data: UI-PRMD", "note": note, "columns": columns, "rows": rows}


def _plots(names: list[str], plots: dict[str, str] | None) -> str:
    if plots is None:
        return ""
    images = "".join(
        f'<img src="plots/{plots[n]}" alt="{html.escape(n.replace("_", " "))}">'
        for n in names
        if n in plots
    )
    return f'<div class="plots">{images}</div>'


def render(sim: dict | None, uiprmd: dict | None, plots: dict[str, str] | None) -> str:
    """The whole page."""
    parts = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>Kinefit — evaluation report</title><style>{STYLE}</style></head><body><main>",
        "<h1>Kinefit — evaluation report</h1>",
        "<p class='muted'>Li et al., <i>Optimization Method of Human Posture Recognition "
        "Based on Kinect V2 Sensor</i>, Biomimetics 10(4):254, 2025, rerun on Kinefit's own "
        "pipeline. <a href='/'>← dashboard</a></p>",
    ]
    if sim is not None:
        plan = sim["plan"]
        parts.append(
            f"<p>Simulator run <b>{html.escape(plan['name'])}</b>: {plan['sessions']} sessions "
            f"({plan['test_sessions']} of test people, {plan['test_reps']} test reps; "
            f"{len(plan['template_people'])} template people, {len(plan['test_people'])} test "
            f"people, {plan['reps']} reps a session). Raw figures: <a href='sim.json'>sim.json"
            "</a>.</p>"
        )
        machine = sim.get("machine")
        parts.append(
            f"<p class='muted'>Machine: {machine['cores']} cores, {machine['workers']} worker "
            f"processes; load average {machine['load_before']:.1f} before, "
            f"{machine['load_after']:.1f} after (times are wall-clock per process: other work "
            "on the machine inflates them).</p>"
            if machine
            else ""
        )
        parts.append(f"<div class='caveat'><b>Caveat.</b> {html.escape(sim['caveat'])}</div>")
        if plots is None:
            parts.append(
                "<p class='caveat'>Plots are missing: matplotlib is not installed (pip install "
                "'kinefit[report]'); the tables below hold every number.</p>"
            )
        for key, table in sim["tables"].items():
            parts.append(render_table(table))
            parts.append(_plots(list(PLOTS_AFTER.get(key, ())), plots))
            if key == "ablation":
                reading = sim["ablation_reading"].strip().replace("**", "")
                parts.append(f"<pre>{html.escape(reading)}</pre>")
    if uiprmd is not None:
        parts.append(render_table(uiprmd_table(uiprmd)))
        parts.append("<p class='muted'>Raw figures: <a href='uiprmd.json'>uiprmd.json</a>.</p>")
    else:
        parts.append(
            "<h2>Real data: UI-PRMD</h2><p class='note'>Not in this report: run <code>kinefit "
            "eval uiprmd DIR --json &gt; uiprmd.json</code> and pass <code>--uiprmd-json "
            "uiprmd.json</code>.</p>"
        )
    parts.append("</main></body></html>")
    return "\n".join(parts)


def write_report(folder: Path, sim: dict | None, uiprmd: dict | None = None) -> Path:
    """Write the report folder (see the module docstring); returns ``index.html``'s path."""
    folder.mkdir(parents=True, exist_ok=True)
    plots = write_plots(sim["sweeps"], folder / "plots") if sim is not None else None
    if sim is not None:
        (folder / "sim.json").write_text(json.dumps(sim, indent=1))
    if uiprmd is not None:
        (folder / "uiprmd.json").write_text(json.dumps(uiprmd, indent=1))
    page = folder / "index.html"
    page.write_text(render(sim, uiprmd, plots))
    return page
