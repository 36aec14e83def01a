"""The static HTML building blocks of eigengait (one style sheet, tables, figures) that the
reproduction pages (:mod:`eigengait.report.ledger_pages`) and the study reports use, and
the zoo gallery page of the demo. Pages link their figures relatively, so a result directory can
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


def render_gallery(summary: Mapping) -> str:
    """The zoo gallery page of a demo summary: every run's table row, its figure and
    animation (relative links), and the skipped models."""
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
    title = summary.get("title", "eigengait demo")
    return page(
        f"{title}: model zoo",
        f"""<p><a href="index.html">&larr; {esc(title)}</a></p>
<h1>Model zoo gallery</h1>
<p>{summary["ok"]} runs finished, {summary["failed"]} failed, {len(summary["skipped"])} models
skipped. Energy drift is max |E(t) - E(0)| / |E(0)| along the run; it is a check only for
conservative scenarios.</p>
{_RUNS_HEAD + "".join(rows) + "</tbody></table>" if rows else ""}
{f"<h2>Skipped models</h2><ul>{skipped}</ul>" if skipped else ""}
<h2>Figures and animations</h2>
{"".join(figures)}
""",
    )


def render_index(summary: Mapping) -> str:
    """The overview page (``index.html``) of a demo summary; the document pages and the
    gallery are written by :func:`eigengait.report.ledger_pages.write_pages`."""
    from eigengait.papers.registry import ledger_summary
    from eigengait.report.ledger_pages import render_overview

    recs = summary.get("reproductions", [])
    return render_overview(summary, summary.get("ledger") or ledger_summary(recs))
