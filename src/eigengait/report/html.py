"""The static HTML pages of eigengait: the demo / reproduction page (zoo runs and the
paper-vs-eigengait tables) and the building blocks the study reports use (one style
sheet, tables, figures). Pages link their figures relatively, so a result directory can
be copied or served as it is."""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from typing import Any

STYLE = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 0.9em; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; }
th { background: #eef; } tr.bad td { background: #fde8e8; }
tr.group th { background: #dde; text-align: left; }
td small { color: #666; }
.media img { max-width: 48%; vertical-align: top; margin: 0.2em; border: 1px solid #ddd; }
pre { background: #f6f6f6; padding: 0.5em; overflow-x: auto; font-size: 0.85em; }
"""


def page(title: str, body: str) -> str:
    """A complete HTML document with the common style sheet."""
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style></head><body>\n"
        f"{body}\n</body></html>\n"
    )


def table(headers: Sequence[str], rows: Sequence[Sequence[Any]], *, classes=None) -> str:
    """An HTML table; cells are escaped (numbers formatted with :func:`format_value`)."""
    from eigengait.papers.ledger import format_value

    esc = html.escape
    head = "".join(f"<th>{esc(h)}</th>" for h in headers)
    body = []
    for k, r in enumerate(rows):
        cls = f" class='{classes[k]}'" if classes else ""
        cells = "".join(f"<td>{esc(format_value(c))}</td>" for c in r)
        body.append(f"<tr{cls}>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def figures(files: Sequence[str]) -> str:
    """Linked images of ``files`` (relative paths)."""
    esc = html.escape
    imgs = "".join(f"<a href='{esc(f)}'><img src='{esc(f)}' alt='{esc(f)}'></a>" for f in files)
    return f"<div class='media'>{imgs}</div>" if imgs else ""


def _fmt(value: Any, spec: str = ".4g") -> str:
    return "" if value is None else format(value, spec)


_RUNS_HEAD = """<table><thead><tr><th>model</th><th>scenario</th><th>status</th><th>events</th>
<th>event counts</th><th>final time [s]</th><th>E(0)</th><th>energy drift</th>
<th>checks</th><th>wall time [s]</th></tr></thead>
<tbody>"""


def render_index(summary: Mapping) -> str:
    """The static HTML page of a demo summary (figures and animations are relative links)."""
    esc = html.escape
    rows = []
    for r in summary["runs"]:
        counts = ", ".join(f"{k} x{v}" for k, v in r["event_counts"].items())
        check = (
            "ok"
            if not r["checks"] and not r["error"]
            else "; ".join([*r["checks"], *([r["error"]] if r["error"] else [])])
        )
        drift = _fmt(r["energy_drift"], ".2e")
        if drift and not r["conservative"]:
            drift += " (dissipative)"
        rows.append(
            f"<tr class='{'bad' if check != 'ok' else 'good'}'><td>{esc(r['model'])}</td>"
            f"<td>{esc(r['scenario'])}</td><td>{esc(str(r['status']))}</td>"
            f"<td>{r['events']}</td><td>{esc(counts)}</td><td>{_fmt(r['t_final'])}</td>"
            f"<td>{_fmt(r['energy_initial'], '.6g')}</td><td>{esc(drift)}</td>"
            f"<td>{esc(check)}</td><td>{_fmt(r['wall_time'], '.2f')}</td></tr>"
        )
    figures = []
    for r in summary["runs"]:
        media = "".join(
            f"<a href='{esc(f)}'><img src='{esc(f)}' alt='{esc(f)}'></a>"
            for f in (r["png"], r["gif"])
            if f
        )
        if media:
            figures.append(
                f"<section><h3>{esc(r['model'])} / {esc(r['scenario'])}</h3>"
                f"<div class='media'>{media}</div></section>"
            )
    skipped = "".join(
        f"<li><b>{esc(s['model'])}</b>: {esc(s['reason'])}</li>" for s in summary["skipped"]
    )
    repros = summary.get("reproductions", [])
    repro_html = render_reproductions(repros) if repros else ""
    repro_count = (
        f", <a href='#reproductions'>{summary['reproductions_ok']} of {len(repros)} paper "
        "reproductions</a> hold"
        if repros
        else ""
    )
    return page(
        summary.get("title", "eigengait demo"),
        f"""<h1>{esc(summary.get("title", "eigengait demo"))}</h1>
{f"<p><b>{esc(summary['note'])}</b></p>" if summary.get("note") else ""}
<p>eigengait {esc(summary["eigengait_version"])}{" (quick)" if summary["quick"] else ""}:
{summary["ok"]} runs finished, {summary["failed"]} failed, {len(summary["skipped"])} models
skipped{repro_count}, {summary["wall_time"]:.1f} s. Energy drift is max |E(t) - E(0)| /
|E(0)| along the run; it is a check only for conservative scenarios.
Data: <a href="summary.json">summary.json</a>.
</p>
{_RUNS_HEAD + "".join(rows) + "</tbody></table>" if rows else ""}
{f"<h2>Skipped models</h2><ul>{skipped}</ul>" if skipped else ""}
{repro_html}
<h2>Figures and animations</h2>
{"".join(figures)}
""",
    )


def _cell(value: Any, unit: str) -> str:
    from eigengait.papers.registry import format_value

    text = format_value(value)
    numeric = isinstance(value, int | float) and not isinstance(value, bool)
    return f"{text} {unit}" if unit and numeric and text else text


def render_reproductions(records: Sequence[Mapping]) -> str:
    """The HTML section of the paper reproductions: one table (a header row per
    reproduction, then its rows or its error) and the figures of each."""
    from eigengait.papers.registry import format_tolerance, reproduction_ok

    esc = html.escape
    body = []
    for rec in records:
        state = "ok" if reproduction_ok(rec) else "FAILED"
        body.append(
            f"<tr class='group'><th colspan='6' id='repro-{esc(rec['key'])}'>"
            f"{esc(rec['title'])} <small>({esc(rec['paper'])}; {rec['passed']}/{rec['total']}"
            f" rows pass, {_fmt(rec['wall_time'], '.1f')} s: {state})</small></th></tr>"
        )
        for r in rec["rows"]:
            note = f"<br><small>{esc(r['note'])}</small>" if r.get("note") else ""
            body.append(
                f"<tr class='{'good' if r['ok'] else 'bad'}'><td>{esc(r['quantity'])}</td>"
                f"<td>{esc(_cell(r['ours'], r['unit']))}{note}</td>"
                f"<td>{esc(_cell(r['published'], r['unit']))}</td>"
                f"<td>{esc(format_tolerance(r))}</td><td>{esc(r['source'])}</td>"
                f"<td>{'pass' if r['ok'] else 'FAIL'}</td></tr>"
            )
        if rec["error"]:
            body.append(f"<tr class='bad'><td colspan='6'>error: {esc(rec['error'])}</td></tr>")
    figures = []
    for rec in records:
        media = "".join(
            f"<a href='{esc(f)}'><img src='{esc(f)}' alt='{esc(f)}'></a>" for f in rec["figures"]
        )
        if media:
            figures.append(
                f"<section><h3>{esc(rec['title'])}</h3><div class='media'>{media}</div></section>"
            )
    passed = sum(r["passed"] for r in records)
    total = sum(r["total"] for r in records)
    ok = sum(reproduction_ok(r) for r in records)
    return f"""<h2 id="reproductions">Paper reproductions</h2>
<p>{ok} of {len(records)} reproductions hold completely; {passed} of {total} rows pass.
Every eigengait value is computed in this run. Where the paper or the spec states a result
without a number, the published column quotes it (tolerance "qualitative"); where the
reference is eigengait's own documented value, the source says so.</p>
<table><thead><tr><th>quantity</th><th>eigengait</th><th>published / reference</th>
<th>tolerance</th><th>source</th><th>pass</th></tr></thead>
<tbody>{"".join(body)}</tbody></table>
{"".join(figures)}
"""
