"""``sea-arm report DIR [DIR ...]``: one HTML page per run (or runs side by side).

The page holds the run's figures, its metrics (ISO/TS 15066 margins coloured: green inside the
limit, red outside), its configuration and a link to its ``replay.html``.
"""

from __future__ import annotations

import base64
import html
import json
import os
import urllib.parse
from pathlib import Path

from .compare import flatten
from .errors import ConfigError
from .outputs import read_inside, refuse_link, write_atomic

STYLE = """body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}td:first-child{text-align:left}
.ok{background:#c8f0c8}.bad{background:#f5b5b0}img{max-width:640px;margin:4px}
pre{background:#f4f4f4;padding:1em;overflow:auto;max-height:30em}"""


def _load(run: Path) -> dict:
    metrics_path = run / "metrics.json"
    if not metrics_path.is_file():
        raise ConfigError("report", str(run), "a run folder with a metrics.json")
    try:
        return json.loads(read_inside(metrics_path, run))
    except json.JSONDecodeError as err:
        raise ConfigError("report", str(metrics_path), f"valid JSON ({err})") from None


def _cell(key: str, value) -> str:
    css = ""
    if "margin" in key and isinstance(value, (int, float)):
        css = ' class="ok"' if value >= 1.0 else ' class="bad"'
    if key.endswith("within_limits") or key.startswith("servo_overload"):
        good = value if key.endswith("within_limits") else not value
        css = ' class="ok"' if good else ' class="bad"'
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return f"<td{css}>{html.escape(text)}</td>"


def default_report_path(runs: list[Path]) -> Path:
    """``report.html`` in a single run's folder; for several, ``compare-report.html`` in the
    folder that holds them all (inside the results tree, not the current folder)."""
    if len(runs) == 1:
        return runs[0] / "report.html"
    return Path(os.path.commonpath([str(r.resolve()) for r in runs])) / "compare-report.html"


def _link(target: Path, page: Path) -> str:
    """A relative, percent-encoded link from ``page`` to ``target`` (a folder name can never
    become a ``javascript:`` or other scheme)."""
    relative = os.path.relpath(target.resolve(), page.resolve().parent)
    return "./" + urllib.parse.quote(Path(relative).as_posix())


def write_report(
    runs: list[str | Path], out: str | Path | None = None, titles: list[str] | None = None
) -> Path:
    """Write the report of ``runs`` to ``out`` (default: :func:`default_report_path`).
    ``titles``: the runs' names on the page (default: their folder names)."""
    runs = [Path(r) for r in runs]
    for run in runs:
        refuse_link(run, "report")
    titles = titles or [run.name or str(run) for run in runs]
    tables = {title: flatten(_load(run)) for title, run in zip(titles, runs, strict=True)}
    out = Path(out) if out is not None else default_report_path(runs)
    refuse_link(out, "report")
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
    for title, run in zip(titles, runs, strict=True):
        parts.append(f"<h2>{html.escape(title)}</h2>")
        replay = run / "replay.html"
        if replay.is_file() and not replay.is_symlink():
            link = html.escape(_link(replay, out))
            parts.append(f'<p><a href="{link}">3D replay (replay.html)</a></p>')
        for image in sorted(run.glob("*.png")):
            data = base64.b64encode(read_inside(image, run)).decode()
            parts.append(
                f'<img alt="{html.escape(image.stem)}" src="data:image/png;base64,{data}">'
            )
        config = run / "config.toml"
        if config.exists():
            text = read_inside(config, run).decode(errors="replace")
            parts.append(
                f"<details><summary>config.toml</summary><pre>{html.escape(text)}</pre></details>"
            )
    parts.append("</body></html>\n")
    write_atomic(out, "\n".join(parts))
    return out
