"""The pages of a reproduction run: ``index.html`` (the ledger's counts per document and
verdict, per document and kind, and a table of contents), one page per document
(``paper-SEED.html``: each reproduction's ledger rows, then its figures at a legible size)
and the zoo gallery (``gallery.html``). :func:`write_pages` writes them all from a summary
of :func:`~eigengait.report.demo.run_demo`; pages link each other and their figures
relatively, so the directory can be copied or served as it is."""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from eigengait.papers.ledger import KINDS, VERDICTS, format_tolerance, format_value
from eigengait.papers.registry import DOCUMENTS, ledger_summary
from eigengait.report.html import page

esc = html.escape

LEDGER_STYLE = """
nav.toc ul { margin: 0.2em 0; } nav.toc li { margin: 0.1em 0; }
td.reproduced { background: #e6f4e6; } td.differs { background: #fdecd2; }
td.not-run { background: #eeeeee; } tr.error td { background: #fde8e8; }
td.claim { max-width: 28em; } td small, p small { color: #555; }
figure { display: inline-block; margin: 0.4em; vertical-align: top; }
figure img { max-width: min(100%, 1000px); border: 1px solid #ddd; }
figcaption { font-size: 0.85em; color: #444; }
table.counts td, table.counts th { text-align: right; }
table.counts td:first-child, table.counts th:first-child { text-align: left; }
"""


def document_page(seed: str) -> str:
    """The file name of the page of document ``seed``."""
    return f"paper-{seed}.html"


def _page(title: str, body: str) -> str:
    return page(title, body).replace("</style>", LEDGER_STYLE + "</style>", 1)


def _value(value: Any, unit: str) -> str:
    text = format_value(value)
    numeric = isinstance(value, int | float) and not isinstance(value, bool)
    return f"{text} {unit}" if unit and numeric and text else text


def _published(r: Mapping) -> str:
    if r["published"] is None:
        target = r.get("target")
        return f"(none; regression against {format_value(target)})" if target is not None else ""
    return _value(r["published"], r["unit"])


def counts_tables(ledger: Mapping, *, link: bool = True) -> str:
    """Two tables: documents x verdicts (with the reproductions that failed with an error)
    and documents x kinds."""
    docs = ledger["documents"]
    kinds = [k for k in (*KINDS, "unclassified") if ledger["total"]["kind"].get(k) is not None]

    def name(seed: str) -> str:
        return f"<a href='{document_page(seed)}'>{esc(seed)}</a>" if link else esc(seed)

    head = "".join(f"<th>{esc(v)}</th>" for v in VERDICTS)
    rows = []
    for seed, c in [*docs.items(), ("total", ledger["total"])]:
        label = "<b>total</b>" if seed == "total" else name(seed)
        cells = "".join(f"<td>{c['verdict'][v]}</td>" for v in VERDICTS)
        rows.append(
            f"<tr><td>{label}</td><td>{c['reproductions']}</td><td>{c['errors']}</td>"
            f"<td>{c['rows']}</td>{cells}</tr>"
        )
    verdicts = (
        "<table class='counts' id='verdicts'><thead><tr><th>document</th><th>reproductions"
        f"</th><th>failed with an error</th><th>rows</th>{head}</tr></thead><tbody>"
        + "".join(rows)
        + "</tbody></table>"
    )
    head = "".join(f"<th>{esc(k)}</th>" for k in kinds)
    rows = []
    for seed, c in [*docs.items(), ("total", ledger["total"])]:
        label = "<b>total</b>" if seed == "total" else name(seed)
        cells = "".join(f"<td>{c['kind'].get(k, 0)}</td>" for k in kinds)
        rows.append(f"<tr><td>{label}</td>{cells}</tr>")
    by_kind = (
        f"<table class='counts' id='kinds'><thead><tr><th>document</th>{head}</tr></thead>"
        "<tbody>" + "".join(rows) + "</tbody></table>"
    )
    return verdicts + by_kind


def _row_html(r: Mapping) -> str:
    claim = esc(r.get("claim") or "")
    if r.get("place"):
        claim += f" <small>({esc(r['place'])})</small>"
    verdict = r.get("verdict", "reproduced" if r["ok"] else "differs")
    detail = r.get("cause") or ""
    if verdict == "not run":
        detail = f"run with: {r.get('command', '')}"
    tol = format_tolerance(r)
    if r.get("tolerance_reason"):
        tol += f"<br><small>{esc(r['tolerance_reason'])}</small>"
    note = f"<br><small>{esc(r['note'])}</small>" if r.get("note") else ""
    source = f"<br><small>{esc(r['source'])}</small>" if r.get("source") else ""
    detail_html = f"<br><small>{esc(detail)}</small>" if detail else ""
    return (
        f"<tr><td>{esc(r['quantity'])}{source}</td><td class='claim'>{claim}</td>"
        f"<td>{esc(r.get('kind', 'unclassified'))}</td><td>{esc(_published(r))}</td>"
        f"<td>{esc(_value(r['ours'], r['unit']))}{note}</td><td>{tol}</td>"
        f"<td class='{verdict.replace(' ', '-')}'>{esc(verdict)}{detail_html}</td></tr>"
    )


_LEDGER_HEAD = (
    "<table class='ledger'><thead><tr><th>quantity</th><th>claim (place)</th><th>kind</th>"
    "<th>published</th><th>eigengait</th><th>tolerance</th><th>verdict</th></tr></thead>"
)


def reproduction_section(rec: Mapping) -> str:
    """One reproduction: heading (with its anchor), its ledger rows, error and figures."""
    c = ledger_summary([rec])["total"]["verdict"]
    counts = ", ".join(f"{n} {v}" for v, n in c.items() if n)
    wall = "" if rec.get("wall_time") is None else f", {rec['wall_time']:.1f} s"
    rows = "".join(_row_html(r) for r in rec["rows"])
    error = (
        f"<table><tbody><tr class='error'><td>failed with an error: {esc(rec['error'])}</td>"
        "</tr></tbody></table>"
        if rec["error"]
        else ""
    )
    figs = "".join(
        f"<figure><a href='{esc(f)}'><img src='{esc(f)}' alt='{esc(rec['title'])}: {esc(f)}'>"
        f"</a><figcaption>{esc(f)}</figcaption></figure>"
        for f in rec["figures"]
    )
    return (
        f"<section id='repro-{esc(rec['key'])}'><h2>{esc(rec['title'])}</h2>"
        f"<p><small>{esc(rec['paper'])}; {counts or 'no rows'}{wall}</small></p>"
        + (_LEDGER_HEAD + f"<tbody>{rows}</tbody></table>" if rows else "")
        + error
        + (f"<div class='figures'>{figs}</div>" if figs else "")
        + "</section>"
    )


def render_document(seed: str, records: Sequence[Mapping], title: str) -> str:
    """The page of document ``seed``: its counts, a contents list and every reproduction."""
    ledger = ledger_summary(records)
    toc = "".join(
        f"<li><a href='#repro-{esc(r['key'])}'>{esc(r['title'])}</a></li>" for r in records
    )
    body = (
        f"<p><a href='index.html'>&larr; {esc(title)}</a></p>"
        f"<h1>{esc(DOCUMENTS.get(seed, seed))}</h1>"
        + counts_tables(ledger, link=False)
        + f"<nav class='toc'><h2>Contents</h2><ul>{toc}</ul></nav>"
        + "".join(reproduction_section(r) for r in records)
    )
    return _page(f"{title}: {seed}", body)


def _intro(summary: Mapping) -> str:
    note = f"<p><b>{esc(summary['note'])}</b></p>" if summary.get("note") else ""
    return (
        f"{note}<p>eigengait {esc(summary['eigengait_version'])}"
        f"{' (quick)' if summary.get('quick') else ''}"
        f"{' (--full: at the paper size)' if summary.get('full') else ''}, "
        f"{summary['wall_time']:.1f} s. Data: <a href='summary.json'>summary.json</a>.</p>"
    )


LEGEND = """<p><small>Every eigengait value is computed in this run. <b>kind</b>:
published-number (a number the paper prints), published-formula (a closed form),
published-statement (qualitative), other-system (the paper's number comes from a system
not modelled here), regression (no published value: our own earlier result).
The published column holds only what the paper prints. The tolerance follows the
paper's printed precision or states why it is looser. <b>verdict</b>: reproduced,
differs (with what we know of the cause: a finding, not a failure), not run (too long for
the demo: the command that runs it).</small></p>"""


def render_overview(summary: Mapping, ledger: Mapping) -> str:
    """``index.html``: the counts, the contents (documents and their reproductions) and
    a link to the zoo gallery."""
    title = summary.get("title", "eigengait demo")
    recs = summary.get("reproductions", [])
    toc = []
    for seed in ledger["documents"]:
        items = "".join(
            f"<li><a href='{document_page(seed)}#repro-{esc(r['key'])}'>{esc(r['title'])}</a></li>"
            for r in recs
            if r.get("seed") == seed
        )
        toc.append(
            f"<li><a href='{document_page(seed)}'>{esc(DOCUMENTS.get(seed, seed))}</a>"
            f"<ul>{items}</ul></li>"
        )
    runs = summary.get("runs", [])
    gallery = (
        f"<li><a href='gallery.html'>Model zoo gallery</a>: {summary['ok']} runs finished, "
        f"{summary['failed']} failed, {len(summary['skipped'])} models skipped</li>"
        if runs or summary.get("skipped")
        else ""
    )
    body = (
        f"<h1>{esc(title)}</h1>{_intro(summary)}"
        + ("<h2 id='ledger'>Ledger</h2>" + counts_tables(ledger) + LEGEND if recs else "")
        + f"<nav class='toc'><h2>Contents</h2><ul>{''.join(toc)}{gallery}</ul></nav>"
    )
    return _page(title, body)


def write_pages(summary: Mapping, out: str | Path) -> list[Path]:
    """Write ``index.html``, one ``paper-SEED.html`` per document that ran and, when the
    summary has zoo runs, ``gallery.html`` into ``out``; returns the paths."""
    from eigengait.report.html import render_gallery

    out = Path(out)
    recs = summary.get("reproductions", [])
    ledger = summary.get("ledger") or ledger_summary(recs)
    title = summary.get("title", "eigengait demo")
    written = [out / "index.html"]
    written[0].write_text(render_overview(summary, ledger))
    for seed in ledger["documents"]:
        path = out / document_page(seed)
        path.write_text(render_document(seed, [r for r in recs if r.get("seed") == seed], title))
        written.append(path)
    if summary.get("runs") or summary.get("skipped"):
        path = out / "gallery.html"
        path.write_text(render_gallery(summary))
        written.append(path)
    return written


__all__ = ["document_page", "render_document", "render_overview", "write_pages"]
