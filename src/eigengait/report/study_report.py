"""The HTML report of a study: figures of every metric over the varied parameters, a
table of the metrics, the failed points with their reasons and the provenance.

Figures (matplotlib, PNG): a heat map per metric over the first two grid dimensions (the
other dimensions at their first index), a line per metric for a one-dimensional grid, a
histogram per metric over random samples, and a map of the point status.
"""

from __future__ import annotations

import html
import json
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from eigengait.report.html import figures, page, table
from eigengait.studies.metadata import label
from eigengait.viz.maps import plot_metric_map  # noqa: F401 - the study figures' map


def write_study_report(dataset, out: str | Path, *, title: str | None = None) -> Path:
    """Write ``out/index.html`` and its figures for a study ``dataset`` (as stored by
    :func:`eigengait.studies.run_study`); returns the page's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = str(dataset.attrs.get("study", "study"))
    files = study_figures(dataset, out, stem=_slug(name))
    body = f"<h1>{html.escape(title or f'Study {name}')}</h1>\n" + study_section(dataset, files)
    path = out / "index.html"
    path.write_text(page(title or f"eigengait study {name}", body))
    return path


def study_section(dataset, files: Sequence[str]) -> str:
    """The HTML of one study: summary line, metric table, figures, failures, provenance."""
    esc = html.escape
    a = dataset.attrs
    metrics = _metrics(dataset)
    dims = ", ".join(f"{d} ({n})" for d, n in dataset.sizes.items())
    status = dataset["status"].values
    rows = []
    for m in metrics:
        v = dataset[m].values[status == 1]
        fin = v[np.isfinite(v)]
        attrs = dataset[m].attrs
        rows.append(
            [
                m,
                attrs.get("long_name", ""),
                attrs.get("units", ""),
                int(fin.size),
                float(fin.min()) if fin.size else "",
                float(fin.mean()) if fin.size else "",
                float(fin.max()) if fin.size else "",
            ]
        )
    failed = np.argwhere(status == 2)
    fail_rows = []
    for where in failed[:50]:
        coords = {
            d: dataset[d].values[i] for d, i in zip(dataset["status"].dims, where, strict=True)
        }
        at = ", ".join(f"{d} = {_num(v)}" for d, v in coords.items())
        fail_rows.append([at, str(dataset["reason"].values[tuple(where)])])
    versions = json.loads(a.get("versions", "{}"))
    prov = [
        ["eigengait", a.get("eigengait_version", "")],
        ["git revision", a.get("git_revision", "")],
        ["seed", a.get("seed", "")],
        ["study digest", a.get("study_digest", "")],
        *[[k, v] for k, v in versions.items()],
    ]
    return f"""<p>{esc(str(a.get("description", "")))}</p>
<p>Model <b>{esc(str(a.get("model", "")))}</b>, analysis <b>{esc(str(a.get("analysis", "")))}</b>;
dimensions {esc(dims)}: {int((status == 1).sum())} of {status.size} points ok,
{int((status == 2).sum())} failed, {int((status == 0).sum())} pending.</p>
<h2>Metrics</h2>
{table(["metric", "meaning", "unit", "points", "min", "mean", "max"], rows)}
<h2>Figures</h2>
{figures([f for f in files if "-diagnostic-" not in f])}
<h3>Solver diagnostics</h3>
{figures([f for f in files if "-diagnostic-" in f]) or "<p>none</p>"}
<h2>Failed points</h2>
{table(["point", "reason"], fail_rows) if fail_rows else "<p>none</p>"}
{"<p>(first 50 shown)</p>" if len(failed) > 50 else ""}
<h2>Provenance</h2>
{table(["item", "value"], prov)}
<details><summary>study file</summary><pre>{esc(str(a.get("study_file", "")))}</pre></details>
"""


def _metrics(dataset) -> list[str]:
    return [v for v in dataset.data_vars if v not in ("status", "reason")]


def _num(v) -> str:
    from eigengait.papers.ledger import format_value

    return format_value(float(v)) if np.ndim(v) == 0 else str(v)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in name)


def study_figures(dataset, out: Path, *, stem: str) -> list[str]:
    """Write the figures of ``dataset`` into ``out``; returns their file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = [d for d in dataset["status"].dims if d in dataset.coords and d != "sample"]
    files = []
    metrics = _metrics(dataset)
    diagnostic = [m for m in metrics if dataset[m].attrs.get("role") == "diagnostic"]
    for var in [*(m for m in metrics if m not in diagnostic), "status", *diagnostic]:
        da = dataset[var]
        small = var in diagnostic
        fig, ax = plt.subplots(figsize=(3.6, 2.8) if small else (5.6, 4.2))
        if len(grid) >= 2:
            sub = da.isel({d: 0 for d in da.dims if d not in grid[:2]})
            x, y = dataset[grid[1]].values, dataset[grid[0]].values
            mesh = ax.pcolormesh(x, y, sub.transpose(grid[0], grid[1]).values, shading="nearest")
            fig.colorbar(mesh, ax=ax, label=label(da))
            ax.set_xlabel(label(dataset[grid[1]]))
            ax.set_ylabel(label(dataset[grid[0]]))
        elif len(grid) == 1 and "sample" not in da.dims:
            ax.plot(dataset[grid[0]].values, da.values, "o-", ms=3)
            ax.set_xlabel(label(dataset[grid[0]]))
            ax.set_ylabel(label(da))
        else:
            vals = np.asarray(da.values, dtype=float).ravel()
            vals = vals[np.isfinite(vals)]
            ax.hist(vals, bins=max(5, min(40, vals.size // 3 or 1)))
            ax.set_xlabel(label(da))
            ax.set_ylabel("points")
        title = "status (0 pending, 1 ok, 2 failed)" if var == "status" else label(da)
        ax.set_title(title, fontsize=8 if small else 10)
        fig.tight_layout()
        name = f"{stem}-diagnostic-{var}.png" if small else f"{stem}-{var}.png"
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        files.append(name)
    return files


__all__ = ["study_figures", "study_section", "write_study_report"]
