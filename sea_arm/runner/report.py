"""``sea-arm report DIR [DIR ...]``: one HTML page per run (or runs side by side).

The page answers first: the verdict (safe, or unsafe and why, per joint, in ``#verdict``), then
a table by joint (servo load as a fraction of its cap, spring deflection against its design
limit, switches; coloured), the run's other safety numbers, the figures, the 3D replay embedded,
every metric, and the configuration.
"""

from __future__ import annotations

import base64
import html
import json
import os
import urllib.parse
from pathlib import Path

import tomllib

from ..errors import ConfigError
from ..io.outputs import can_create_in, read_inside, refuse_link, write_atomic
from ..io.tables import flatten
from ..safety.verdict import JOINT_ROWS, judge

STYLE = """body{font-family:sans-serif;margin:2em;max-width:1400px}table{border-collapse:collapse}
td,th{border:1px solid #ccc;padding:2px 8px;text-align:right}td:first-child{text-align:left}
.ok{background:#c8f0c8}.warn{background:#fbe7a1}.bad{background:#f5b5b0}.touch{background:#dfe7fb}
img{max-width:640px;margin:4px}
#verdict,.verdict{font-size:1.4em;padding:.6em 1em;border-radius:6px;margin:1em 0}
.safe{background:#c8f0c8;border:2px solid #3a3}
.neutral{background:#eee;border:2px solid #999}.unsafe{background:#f5b5b0;border:2px solid #c33}
.verdict ul,#verdict ul{font-size:.75em;margin:.3em 0}
iframe{width:100%;height:560px;border:1px solid #ccc}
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


RUN_ROWS = (  # run-level safety numbers (flattened metric key, label with unit)
    ("peak_contact_force_n", "peak contact force [N]"),
    ("iso15066.quasi_static_limit_n", "ISO/TS 15066 quasi-static limit [N]"),
    ("iso15066.margin", "ISO/TS 15066 margin (limit / peak) [-]"),
    ("recovery_time_s", "back on the gesture after [s]"),
    ("hand_position_error_m", "palm error at the grip [m]"),
    ("max_hand_deviation_m", "largest palm deviation [m]"),
    ("any_nan", "NaN in the log"),
)


def _fmt(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return f"{value:.3g}"
    return "" if value is None else str(value)


def _joint_css(key: str, value) -> str:
    """Colour a cell by how close it is to its limit."""
    if key == "servo_overload" and isinstance(value, bool):
        return "bad" if value else "ok"
    if key == "servo_at_cap_s" and isinstance(value, (int, float)):
        from ..safety.metrics import OVERLOAD_MIN_S

        return "bad" if value >= OVERLOAD_MIN_S else ("touch" if value > 0 else "ok")
    if key == "servo_load" and isinstance(value, (int, float)):  # at the cap: a touch (blue)
        return "touch" if value >= 0.999 else ("warn" if value > 0.8 else "ok")  # unless held
    if key == "deflection_fraction" and isinstance(value, (int, float)):
        return "bad" if value > 1.0 else ("warn" if value > 0.8 else "ok")
    if key == "false_switches" and isinstance(value, int):
        return "bad" if value else "ok"
    return ""


def _verdict_html(verdict, element_id: str | None) -> str:
    attr = f' id="{element_id}"' if element_id else ""
    if not verdict.checked:
        return (
            f'<div{attr} class="verdict neutral"><b>NO VERDICT</b>: no safety criterion '
            "applies to this scenario (a measurement); its numbers are below</div>"
        )
    css = "safe" if verdict.safe else "unsafe"
    head = "SAFE" if verdict.safe else "UNSAFE"
    judged = ", ".join(verdict.checked) or "nothing"
    if verdict.safe:
        body = f"every criterion met ({html.escape(judged)})"
        items = ""
    else:
        body = f"{len(verdict.failures)} criterion(s) failed (judged: {html.escape(judged)})"
        items = "<ul>" + "".join(f"<li>{html.escape(f)}</li>" for f in verdict.failures) + "</ul>"
    return f'<div{attr} class="verdict {css}"><b>{head}</b>: {body}{items}</div>'


def _joint_table(verdict) -> str:
    joints = list(verdict.joints)
    if not joints:
        return ""
    rows = ["<table><tr><th>by joint</th>"
            + "".join(f"<th>{html.escape(j)}</th>" for j in joints) + "</tr>"]  # fmt: skip
    for key, label in JOINT_ROWS:
        values = [verdict.joints[j].get(key) for j in joints]
        if all(v is None for v in values):
            continue
        cells = "".join(
            f'<td class="{_joint_css(key, v)}">{html.escape(_fmt(v))}</td>' for v in values
        )
        rows.append(f"<tr><td>{html.escape(label)}</td>{cells}</tr>")
    return "\n".join(rows) + "</table>"


def _run_table(metrics: dict) -> str:
    flat = flatten(metrics)
    rows = []
    for key, label in RUN_ROWS:
        value = flat.get(key, metrics.get(key))
        if value is None and key not in metrics:
            continue
        css = ""
        if key == "iso15066.margin" and isinstance(value, (int, float)):
            css = "ok" if value >= 1.0 else "bad"
        if key == "any_nan":
            css = "bad" if value else "ok"
        rows.append(f'<tr><td>{html.escape(label)}</td><td class="{css}">'
                    f"{html.escape(_fmt(value))}</td></tr>")  # fmt: skip
    return "<table>" + "\n".join(rows) + "</table>" if rows else ""


def _config(run: Path) -> tuple[dict, str]:
    path = run / "config.toml"
    if not path.exists():
        return {}, ""
    text = read_inside(path, run).decode(errors="replace")
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as err:
        raise ConfigError("report", str(path), f"valid TOML ({err})") from None


def _check_report_path(out: Path) -> None:
    """One line for an output the report cannot be, or must not replace: a folder, a file that
    is not a report, a path whose folder does not exist or cannot be written."""
    if out.is_dir() or not out.name:
        raise ConfigError("--out", str(out), "a file name ending in .html (this is a folder)")
    if out.suffix.lower() not in (".html", ".htm"):
        raise ConfigError("--out", str(out), "a file name ending in .html")
    if not out.parent.is_dir():
        raise ConfigError("--out", str(out), f"a file in an existing folder ({out.parent} is not)")
    if not os.access(out.parent, os.W_OK | os.X_OK) or not can_create_in(out.parent):
        raise ConfigError("--out", str(out), f"a file in a writable folder ({out.parent} is not)")


def write_report(
    runs: list[str | Path], out: str | Path | None = None, titles: list[str] | None = None
) -> Path:
    """Write the report of ``runs`` to ``out`` (default: :func:`default_report_path`).
    ``titles``: the runs' names on the page (default: their folder names)."""
    runs = [Path(r) for r in runs]
    for run in runs:
        refuse_link(run, "report")
    titles = titles or [run.name or str(run) for run in runs]
    loaded = [(_load(run), *_config(run)) for run in runs]
    verdicts = [judge(metrics, config) for metrics, config, _ in loaded]
    out = Path(out) if out is not None else default_report_path(runs)
    refuse_link(out, "report")
    _check_report_path(out)
    single = len(runs) == 1
    names = " vs ".join(titles)
    parts = [
        f"<!DOCTYPE html><html><head><meta charset=utf-8><title>sea-arm: {html.escape(names)}"
        f"</title><style>{STYLE}</style></head><body>",
        f"<h1>sea-arm: {html.escape(names)}</h1>",
    ]
    if single:
        metrics, config, _ = loaded[0]
        parts.append(_verdict_html(verdicts[0], "verdict"))
        parts.append(f"<p>scenario {html.escape(str(metrics.get('scenario', '?')))}, controller "
                     f"{html.escape(str(config.get('controller', {}).get('mode', '?')))}, seed "
                     f"{html.escape(str(config.get('seed', '?')))}</p>")  # fmt: skip
    else:
        parts.append('<div id="verdict"><table><tr><th>run</th><th>verdict</th></tr>')
        for title, v in zip(titles, verdicts, strict=True):
            text = "SAFE" if v.safe else "UNSAFE: " + "; ".join(v.failures)
            parts.append(f'<tr><td>{html.escape(title)}</td><td class="{"ok" if v.safe else "bad"}"'
                         f">{html.escape(text)}</td></tr>")  # fmt: skip
        parts.append("</table></div>")
    for title, run, (metrics, _, text), verdict in zip(titles, runs, loaded, verdicts, strict=True):
        if not single:
            parts.append(f"<h2>{html.escape(title)}</h2>")
            parts.append(_verdict_html(verdict, None))
        made = metrics.get("provenance")
        if isinstance(made, dict):
            v, e = made.get("versions", {}), lambda x: html.escape(str(x))
            parts.append(
                f"<p class=provenance>made by sea-arm {e(made.get('sea_arm'))}: "
                f"<code>{e(made.get('command'))}</code> (Python {e(v.get('python'))}, pybullet "
                f"{e(v.get('pybullet'))}, pin {e(v.get('pin'))}; "
                f"{e(made.get('machine', {}).get('cpu'))})</p>"
            )
        parts.append(_joint_table(verdict))
        parts.append(_run_table(metrics))
        for image in sorted(run.glob("*.png")):
            data = base64.b64encode(read_inside(image, run)).decode()
            parts.append(f'<img alt="{html.escape(image.stem)}" '
                         f'src="data:image/png;base64,{data}">')  # fmt: skip
        replay = run / "replay.html"
        if replay.is_file() and not replay.is_symlink():
            link = html.escape(_link(replay, out))
            parts.append(f'<h3>3D replay</h3><iframe src="{link}" title="3D replay"></iframe>'
                         f'<p><a href="{link}">open the replay alone</a></p>')  # fmt: skip
        flat = flatten(metrics)
        rows = "".join(f"<tr><td>{html.escape(k)}</td>{_cell(k, flat[k])}</tr>" for k in flat)
        parts.append(f"<details><summary>every metric</summary><table>{rows}</table></details>")
        if text:
            parts.append(f"<details><summary>config.toml</summary><pre>{html.escape(text)}"
                         "</pre></details>")  # fmt: skip
    parts.append("</body></html>\n")
    write_atomic(out, "\n".join(parts))
    return out


def is_campaign(folder: Path) -> bool:
    return (folder / "campaign.json").is_file() and (folder / "summary.json").is_file()


def write_campaign_report(folder: str | Path, out: str | Path | None = None) -> Path:
    """The report of a campaign folder: its counts, pass rates, PFL per body region, extremes
    per joint, worst cases (each with its replay command) and envelope figure, from its
    ``summary.json`` only."""
    folder = Path(folder)
    refuse_link(folder, "report")
    try:
        summary = json.loads(read_inside(folder / "summary.json", folder))
    except json.JSONDecodeError as err:
        raise ConfigError("report", str(folder / "summary.json"), f"valid JSON ({err})") from None
    out = Path(out) if out is not None else folder / "report.html"
    refuse_link(out, "report")
    _check_report_path(out)
    e = lambda x: html.escape(str(x))  # noqa: E731
    safe = summary.get("safe", 0) == summary.get("rows") and not summary.get("errors")
    parts = [
        f"<!DOCTYPE html><html><head><meta charset=utf-8><title>sea-arm campaign: "
        f"{e(folder.name)}</title><style>{STYLE}</style></head><body>",
        f"<h1>sea-arm campaign: {e(folder.name)}</h1>",
        f'<div id="verdict" class="{"ok" if safe else "bad"}">{e(summary.get("safe"))} of '
        f"{e(summary.get('rows'))} people safe, {e(summary.get('errors'))} errors "
        f"({e(summary.get('scenario'))}, seed {e(summary.get('seed'))}, fidelity "
        f"{e(summary.get('fidelity'))})</div>",
    ]
    made = summary.get("provenance")
    if isinstance(made, dict):
        parts.append(f"<p class=provenance>made by sea-arm {e(made.get('sea_arm'))}: "
                     f"<code>{e(made.get('command'))}</code></p>")  # fmt: skip
    rates = "".join(f"<tr><td>{e(k)}</td><td>{'-' if v is None else f'{v:.3f}'}</td></tr>"
                    for k, v in summary.get("pass_rate", {}).items())  # fmt: skip
    parts.append(f"<h2>Pass rate per criterion</h2><table>{rates}</table>")
    pfl = summary.get("pfl")
    if pfl:
        rows = "".join(
            f"<tr><td>{e(r)}</td><td>{v['pass_rate']:.3f}</td>"
            f"<td>{v.get('min_margin_m_s', float('nan')):+.3f} (#{e(v.get('min_margin_sample'))})"
            f"</td><td>{v.get('median_margin_m_s', float('nan')):+.3f}</td></tr>"
            for r, v in pfl["by_region"].items()
        )
        parts.append("<h2>Power and force limiting per body region</h2><table><tr><th>region"
                     "</th><th>pass rate</th><th>smallest margin [m/s]</th><th>median</th></tr>"
                     f"{rows}</table>")  # fmt: skip
    joints = "".join(
        f"<tr><td>{e(j)}</td><td>{v.get('peak_servo_load', 0):.2f}</td><td>{v.get('overloads')}"
        f"</td><td>{v.get('cap_touches', 0)} (longest {v.get('longest_at_cap_ms', 0):.0f} ms)</td>"
        + (
            f"<td>{v['peak_deflection_deg']:.1f} / {v.get('design_deflection_deg') or '-'}</td>"
            if "peak_deflection_deg" in v
            else "<td>- (no spring)</td>"
        )
        + "</tr>"
        for j, v in summary.get("by_joint", {}).items()
    )
    parts.append("<h2>By joint</h2><table><tr><th>joint</th><th>peak servo load</th><th>"
                 "overloads (20 ms or more at the cap)</th><th>touches of the cap</th><th>peak "
                 f"deflection / design [deg]</th></tr>{joints}</table>")  # fmt: skip

    def margin(case: dict) -> str:
        return "-" if case["margin"] is None else f"{case['margin']:+.3f}"

    cases = "".join(
        f"<tr><td>#{c['index']}</td><td>{e(c['kind'])}</td><td>{e(c['criterion'])}</td>"
        f"<td>{margin(c)}</td><td>{e('; '.join(c['failures']))}</td>"
        f"<td><code>{e(c['replay'])}</code></td></tr>"
        for c in summary.get("worst_cases", [])
    )
    parts.append("<h2>Worst cases</h2><table><tr><th>sample</th><th>kind</th><th>criterion"
                 "</th><th>margin</th><th>failures</th><th>replay</th></tr>"
                 f"{cases}</table>")  # fmt: skip
    envelope = folder / "envelope.png"
    if envelope.is_file():
        data = base64.b64encode(read_inside(envelope, folder)).decode()
        parts.append(f'<img alt="envelope" src="data:image/png;base64,{data}">')
    parts.append("</body></html>\n")
    write_atomic(out, "\n".join(parts))
    return out
