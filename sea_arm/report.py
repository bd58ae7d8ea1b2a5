"""``sea-arm report DIR [DIR ...]``: one HTML page per run (or runs side by side).

The page holds the run's figures, its metrics (ISO/TS 15066 margins coloured: green inside the
limit, red outside), its configuration and a link to its ``replay.html``.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path

from .compare import flatten
from .errors import ConfigError

STYLE = """body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}td:first-child{text-align:left}
.ok{background:#c8f0c8}.bad{background:#f5b5b0}img{max-width:640px;margin:4px}
pre{background:#f4f4f4;padding:1em;overflow:auto;max-height:30em}"""


def _load(run: Path) -> dict:
    metrics_path = run / "metrics.json"
    if not metrics_path.is_file():
        raise ConfigError("report", str(run), "a run folder with a metrics.json")
    return json.loads(metrics_path.read_text())


def _cell(key: str, value) -> str:
    css = ""
    if "margin" in key and isinstance(value, (int, float)):
        css = ' class="ok"' if value >= 1.0 else ' class="bad"'
    if key.endswith("within_limits") or key.startswith("servo_overload"):
        good = value if key.endswith("within_limits") else not value
        css = ' class="ok"' if good else ' class="bad"'
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return f"<td{css}>{html.escape(text)}</td>"


def write_report(runs: list[str | Path], out: str | Path | None = None) -> Path:
    """Write the report of ``runs`` to ``out`` (default: ``report.html`` in the single run's
    folder, or ``compare-report.html`` in the current folder for several)."""
    runs = [Path(r) for r in runs]
    tables = {run.name or str(run): flatten(_load(run)) for run in runs}
    if out is None:
        out = runs[0] / "report.html" if len(runs) == 1 else Path("compare-report.html")
    out = Path(out)
    keys = sorted({k for row in tables.values() for k in row})
    parts = [
        f"<!DOCTYPE html><html><head><meta charset=utf-8><title>sea-arm report</title>"
        f"<style>{STYLE}</style></head><body>"
    ]
    names = " vs ".join(tables)
    parts.append(f"<h1>sea-arm: {html.escape(names)}</h1>")
    parts.append(
        "<h2>Metrics</h2><table><tr><th>metric</th>"
        + "".join(f"<th>{html.escape(n)}</th>" for n in tables)
        + "</tr>"
    )
    for key in keys:
        cells = "".join(_cell(key, tables[n].get(key, "")) for n in tables)
        parts.append(f"<tr><td>{html.escape(key)}</td>{cells}</tr>")
    parts.append("</table>")
    for run in runs:
        parts.append(f"<h2>{html.escape(run.name)}</h2>")
        replay = run / "replay.html"
        if replay.exists():
            link = os.path.relpath(replay.resolve(), out.resolve().parent)
            parts.append(f'<p><a href="{html.escape(str(link))}">3D replay (replay.html)</a></p>')
        for image in sorted(run.glob("*.png")):
            data = base64.b64encode(image.read_bytes()).decode()
            parts.append(
                f'<img alt="{html.escape(image.stem)}" src="data:image/png;base64,{data}">'
            )
        config = run / "config.toml"
        if config.exists():
            parts.append(
                f"<details><summary>config.toml</summary><pre>"
                f"{html.escape(config.read_text())}</pre></details>"
            )
    parts.append("</body></html>\n")
    out.write_text("\n".join(parts))
    return out
