"""``eigengait demo``: flagship simulations of the model zoo with figures and animations,
and the paper reproductions of the modes and orbits layers.

Every zoo model's ``SCENARIOS`` are run (``--quick``: the first scenario of the three
flagship models only, with short animations). Each run writes a PNG of its states against
time and a GIF animation; ``index.html`` shows them with a table of every run (model,
scenario, status, events, final time, energy drift, checks) and ``summary.json`` holds the
same table as data. A model whose module fails to import, or a run that fails, is listed
with its reason and the demo goes on.

Then the reproductions of :mod:`eigengait.papers.registry` run (``--quick``: only
the cheap eigenmodes Fig. 4; ``--models``: those whose models were all asked for): their
figures and a paper-vs-eigengait table (quantity, eigengait value, published value,
tolerance, pass) go into ``index.html`` and ``summary.json`` (``reproductions``). A
reproduction that fails is reported with its error and the demo goes on.
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from tqdm import tqdm

from eigengait import __version__
from eigengait.errors import SimulationError
from eigengait.report.html import _fmt
from eigengait.report.ledger_pages import write_pages

FLAGSHIP = ("slip", "compass_gait", "bouncing_ball")  # shown first, and the --quick set
MAX_FRAMES, QUICK_FRAMES = 120, 30
DRIFT_TOL = 1e-6  # relative energy drift allowed in a conservative scenario


def demo_plan(
    *, quick: bool = False, models: Sequence[str] | None = None
) -> tuple[list[tuple[str, str, dict]], list[dict]]:
    """The runs ``(model, scenario, spec)`` and the skipped models ``{"model", "reason"}``
    (unknown names, modules that fail to import, modules without ``SCENARIOS``)."""
    from eigengait import robots
    from eigengait.errors import ModelLoadError
    from eigengait.robots.loading import load_module

    zoo = robots.names()
    if models is None:
        chosen = [m for m in FLAGSHIP if m in zoo]
        if not quick:
            chosen += [m for m in zoo if m not in FLAGSHIP]
    else:
        chosen = list(models)
    runs, skipped = [], []
    for name in chosen:
        try:
            module = load_module(name)
        except (ModelLoadError, ValueError) as err:
            skipped.append({"model": name, "reason": str(err)})
            continue
        scenarios = dict(getattr(module, "SCENARIOS", {}) or {})
        if not scenarios:
            skipped.append({"model": name, "reason": "the module defines no SCENARIOS"})
            continue
        items = list(scenarios.items())
        if quick:
            items = items[:1]
        runs += [(name, scen, dict(spec)) for scen, spec in items]
    return runs, skipped


def run_demo(
    out: str | Path,
    *,
    quick: bool = False,
    models: Sequence[str] | None = None,
    progress: bool = True,
    reproductions: Sequence[str] | None = None,
    title: str = "eigengait demo",
    note: str | None = None,
    full: bool = False,
) -> dict:
    """Run the demo into the directory ``out``; returns the summary (also written to
    ``out/summary.json``, with ``out/index.html``). ``reproductions``: keys of the
    reproductions to run (``[]``: none; default: see
    :func:`~eigengait.papers.registry.reproduction_plan`); ``full``: run them at
    the paper's size where the demo runs a smaller one."""
    from eigengait.papers.registry import (
        ledger_summary,
        reproduction_ok,
        reproduction_plan,
        run_reproduction,
    )

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    plan, skipped = demo_plan(quick=quick, models=models)
    repro_plan = reproduction_plan(quick=quick, models=models, keys=reproductions)
    cache: dict = {}
    runs = []
    bar = tqdm(plan, desc="eigengait demo", unit="run", disable=not (progress and plan), leave=True)
    for name, scen, spec in bar:
        bar.set_postfix_str(f"{name}/{scen}")
        runs.append(_run_one(out, name, scen, spec, cache, QUICK_FRAMES if quick else MAX_FRAMES))
    bar.close()
    repros = []
    if repro_plan:
        bar = tqdm(repro_plan, desc="reproductions", unit="repro", disable=not progress, leave=True)
        for repro in bar:
            bar.set_postfix_str(repro.key)
            repros.append(run_reproduction(out, repro, full=full))
        bar.close()
    summary = {
        "eigengait_version": __version__,
        "quick": quick,
        "full": full,
        "out": str(out),
        "runs": runs,
        "skipped": skipped,
        "ok": sum(r["error"] is None for r in runs),
        "failed": sum(r["error"] is not None for r in runs),
        "reproductions": repros,
        "reproductions_ok": sum(reproduction_ok(r) for r in repros),
        "reproductions_failed": sum(not reproduction_ok(r) for r in repros),
        "ledger": ledger_summary(repros),
        "wall_time": time.perf_counter() - start,
        "title": title,
        "note": note,
    }
    from eigengait.serialize import jsonable

    (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=1, allow_nan=False))
    write_pages(summary, out)
    return summary


def _system(name: str, options: Mapping, cache: dict):
    from eigengait import robots
    from eigengait.errors import ModelLoadError

    key = (name, tuple(sorted(options.items())))
    if key not in cache:
        try:
            cache[key] = robots.get(name, **options)
        except ValueError:
            raise
        except Exception as err:
            raise ModelLoadError(
                f"model {name!r} failed to build: {type(err).__name__}: {err}"
            ) from err
    return cache[key]


def _run_one(out: Path, name: str, scen: str, spec: dict, cache: dict, frames: int) -> dict:
    """One scenario: simulate, check, plot and animate; never raises."""
    from eigengait.robots.loading import load_module
    from eigengait.sim import SimOptions, simulate
    from eigengait.viz import animate_trajectory, plot_trajectory
    from eigengait.viz.plots import energy_samples

    row: dict[str, Any] = {
        "model": name,
        "scenario": scen,
        "status": None,
        "events": 0,
        "event_counts": {},
        "t_final": None,
        "energy_initial": None,
        "energy_drift": None,
        "conservative": bool(spec.get("conservative")),
        "checks": [],
        "png": None,
        "gif": None,
        "error": None,
        "wall_time": None,
    }
    t0 = time.perf_counter()
    traj = None
    try:
        system = _system(name, spec.get("options", {}) or {}, cache)
        kw = {
            k: spec[k]
            for k in ("params", "inputs", "mode", "t_final", "until", "t_max")
            if k in spec
        }
        opts = SimOptions(method=spec.get("method", "erk"))
        traj = simulate(system, spec.get("init"), options=opts, **kw)
    except SimulationError as err:
        row["error"] = f"SimulationError ({err.status}): {err}"
        traj = err.partial
    except Exception as err:  # keep going: the demo reports every failure in the table
        row["error"] = f"{type(err).__name__}: {err}"
    if traj is not None:
        row.update(
            status=traj.status,
            events=len(traj.events),
            t_final=traj.t_final,
            event_counts=dict(Counter(e.name for e in traj.events)),
        )
        energy = energy_samples(traj)
        if energy is not None and energy.size:
            row["energy_initial"] = float(energy[0])
            row["energy_drift"] = float(abs(energy - energy[0]).max() / max(abs(energy[0]), 1e-12))
        row["checks"] = _checks(row, spec)
        stem = f"{name}-{scen}"
        try:
            plot_trajectory(
                traj,
                out / f"{stem}.png",
                title=f"{name} / {scen}: {traj.status}, {len(traj.events)} events",
            )
            row["png"] = f"{stem}.png"
            drawing = getattr(load_module(name), "DRAWING", None)
            animate_trajectory(traj, out / f"{stem}.gif", max_frames=frames, drawing=drawing)
            row["gif"] = f"{stem}.gif"
        except Exception as err:
            row["error"] = row["error"] or f"drawing failed: {type(err).__name__}: {err}"
    row["wall_time"] = time.perf_counter() - t0
    return row


def _checks(row: dict, spec: dict) -> list[str]:
    """Problems with a finished run against its scenario's declared expectations."""
    problems = []
    if row["events"] < spec.get("min_events", 0):
        problems.append(f"expected at least {spec['min_events']} events, got {row['events']}")
    drift = row["energy_drift"]
    if spec.get("conservative") and drift is not None and drift > DRIFT_TOL:
        problems.append(f"energy drift {drift:.2g} > {DRIFT_TOL:g} in a conservative run")
    return problems


def demo_text(summary: Mapping) -> str:
    """Plain-text report of a demo summary (one line per run)."""
    lines = [
        f"{summary.get('title', 'eigengait demo')}: {summary['ok']} runs ok, "
        f"{summary['failed']} failed, "
        f"{len(summary['skipped'])} models skipped ({summary['wall_time']:.1f} s)"
    ]
    for r in summary["runs"]:
        state = (
            "ok"
            if not r["checks"] and not r["error"]
            else "; ".join([*r["checks"], *([r["error"]] if r["error"] else [])])
        )
        lines.append(
            f"  {r['model']}/{r['scenario']}: {r['status']}, {r['events']} events, "
            f"t_final {_fmt(r['t_final'])}, drift {_fmt(r['energy_drift'], '.2e')}"
            f" - {state}"
        )
    lines += [f"  skipped {s['model']}: {s['reason']}" for s in summary["skipped"]]
    repros = summary.get("reproductions", [])
    if repros:
        total = summary.get("ledger", {}).get("total") or {}
        verdicts = ", ".join(f"{n} {v}" for v, n in total.get("verdict", {}).items())
        lines.append(
            f"reproductions: {len(repros)} ran, "
            f"{sum(r['error'] is not None for r in repros)} failed with an error; "
            f"{total.get('rows', 0)} ledger rows: {verdicts}"
        )
    for rec in repros:
        c = rec.get("tally", {}).get("verdict", {})
        lines.append(
            f"  {rec['key']}: "
            + (", ".join(f"{n} {v}" for v, n in c.items()) or "no rows")
            + f" ({_fmt(rec['wall_time'], '.1f')} s)"
            + (f" - error: {rec['error']}" if rec["error"] else "")
        )
        for r in rec["rows"]:
            if r.get("verdict", "differs" if not r["ok"] else "") == "differs":
                cause = f" ({r['cause']})" if r.get("cause") else ""
                lines.append(
                    f"    differs {r['quantity']}: ours {r['ours']}, published "
                    f"{r['published']}{cause}"
                )
    lines.append(f"wrote {Path(summary['out']) / 'index.html'}")
    return "\n".join(lines)
