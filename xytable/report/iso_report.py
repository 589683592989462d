"""The circular test on one HTML page: the sheet, the ISO figures and the diagnosis of every run, self-contained."""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

from xytable.analysis.ballbar import NOISE_SE
from xytable.report.polar_plot import sheet_lines

STYLE = """body{font:14px/1.4 system-ui,sans-serif;max-width:1100px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;padding:3px 8px;text-align:left}
th{background:#f3f3f3}img{max-width:100%}h2{margin-top:1.5em}"""


def _table(rows: list[tuple[str, str]], head: tuple[str, str] | None = None) -> str:
    top = f"<tr><th>{html.escape(head[0])}</th><th>{html.escape(head[1])}</th></tr>" if head else ""
    body = "".join(
        f"<tr><th colspan=2>{html.escape(k)}</th></tr>"
        if k and not v
        else f"<tr><td>{html.escape(k)}</td><td>{html.escape(v)}</td></tr>"
        if k
        else ""
        for k, v in rows
    )
    return f"<table>{top}{body}</table>"


def write_html(reports: dict[str, dict[str, Any]], sheet_png: Path, path: Path) -> str:
    """``path``: the sheet image embedded, then each run's figures, diagnosis and conditions."""
    image = base64.b64encode(sheet_png.read_bytes()).decode()
    parts = [
        f"<!doctype html><meta charset=utf-8><title>Circular test (ISO 230-4)</title><style>{STYLE}</style>",
        "<h1>Circular test (ISO 230-4)</h1>",
        f'<img alt="polar sheet" src="data:image/png;base64,{image}">',
    ]
    for label, rep in reports.items():
        parts.append(f"<h2>{html.escape(label)}</h2>")
        parts.append(_table(sheet_lines(rep)))
        if rep.get("diagnostics"):
            spikes = [
                (
                    f"{s['direction']} {s['axis'].upper()} at {s['angle_deg']:g}°",
                    f"{s['height_m'] * 1e6:+.1f} µm, peak {s['peak_deg']:.1f}° after, decay {s['decay_deg']:.1f}°"
                    + ("" if s.get("decay_s") is None else f" ({s['decay_s'] * 1e3:.0f} ms)"),
                )
                for s in rep["diagnostics"]["reversal_spikes"]
            ]
            parts.append(_table(spikes, ("reversal spike (the diagnosis' friction term)", "height, peak, decay")))
    parts.append(
        "<p>Diagnosis terms: see <code>xytable/analysis/ballbar.py</code> for each cause's model.  A backlash within"
        f" its noise ({NOISE_SE:g} standard errors) is none the data can tell from 0; a cause's share is its share"
        " of the radial error's variance, cov(cause, total) / var(total), and the causes' shares and the"
        " unexplained one add up to 100%.</p>"
    )
    path.write_text("\n".join(parts) + "\n")
    return path.name
