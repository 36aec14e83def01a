"""Command-line front end of :mod:`eigengait.control`: ``eigengait controllers`` and the
``--controller CTRL --ctrl-set p=v,...`` arguments of ``simulate`` and ``orbit``.

Examples::

    eigengait controllers --json
    eigengait simulate jumping_leg --controller bangbang --ctrl-set energy=0.3,gamma=1 \\
        --t-final 5 --json
    eigengait orbit jumping_leg --controller bangbang --ctrl-set gamma=0 --section apex \\
        --guess x_b2=0.17 --coordinates x_b2,q1,q2,q1d,q2d --json

``--ctrl-set`` values are keyword arguments of the controller's constructor, so they are
validated like any construction (negative gains, unreachable thresholds, zero weights
exit 2). The registry entry supplies the model's build options (``ground=compliant``), a
start state (merged under ``--init``) and integrator settings (``--method`` etc. win).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from eigengait.cli.common import (
    check_names,
    load_module,
    parse_assignments,
    parse_options,
    resolve_options,
)


def register(subparsers) -> None:
    """Add ``controllers`` to the ``eigengait`` sub-command parser."""
    p = subparsers.add_parser("controllers", help="list the closed-loop controllers")
    p.add_argument(
        "--json", action="store_true", help="print one JSON object on stdout instead of text"
    )
    p.set_defaults(func=cmd_controllers)


def add_controller_arguments(p: argparse.ArgumentParser) -> None:
    """``--controller`` and ``--ctrl-set`` for a per-model command."""
    p.add_argument(
        "--controller",
        metavar="CTRL",
        help="close the loop with CTRL (see 'eigengait controllers')",
    )
    p.add_argument(
        "--ctrl-set",
        action="append",
        metavar="P=V,...",
        help="controller settings (with --controller)",
    )


def cmd_controllers(args: argparse.Namespace) -> tuple[dict, str]:
    from eigengait.control.registry import controller_info, controller_names

    rows = [controller_info(n) for n in controller_names()]
    width = max((len(r["name"]) for r in rows), default=4)
    lines = [
        f"{r['name']:<{width}}  {r['summary']} (models: {', '.join(r['models'])})" for r in rows
    ]
    return {"controllers": rows, "count": len(rows)}, "\n".join(lines)


def controlled_system(args: argparse.Namespace):
    """``(entry, closed_system, module, options)`` for ``args.name`` with ``--controller``
    (``--option`` strings merged over the controller's build options)."""
    from eigengait.control.registry import closed_loop_model, get_controller

    entry = get_controller(args.controller)
    settings = parse_assignments(getattr(args, "ctrl_set", None), "--ctrl-set")
    module = load_module(args.name)
    # --option strings -> the model's typed choices (pitch=true -> True), as without a controller
    given = resolve_options(args.name, module, parse_options(args.option))
    closed = closed_loop_model(args.controller, args.name, options=given, settings=settings)
    return entry, closed, module, {**entry.models.get(args.name, {}), **given}


def controlled_with_values(args: argparse.Namespace):
    """Drop-in for :func:`~eigengait.cli.common.build_model_with_values` with
    ``--controller``: returns a function of the same signature whose values also hold
    ``controller`` (the registry entry) and the entry's start state under ``init``."""

    def build(name: str, option_texts: Sequence[str] | None, **groups):
        parsed = {key: parse_assignments(texts, flag) for key, (_, flag, texts) in groups.items()}
        entry, system, module, opts = controlled_system(args)
        names = {"parameter": system.parameter_names, "state": system.state_names,
                 "input": system.input_names}  # fmt: skip
        for key, (kind, flag, _) in groups.items():
            check_names(kind, flag, parsed[key], names[kind])
        if "init" in parsed and entry.init is not None:
            parsed["init"] = {**entry.init(system), **parsed["init"]}
        if "init" in parsed and entry.check is not None:
            entry.check(system, parsed["init"])
        parsed["controller"] = entry
        return system, module, opts, parsed

    return build


def controller_payload(entry, traj) -> dict:
    """The controller block of a ``simulate --controller`` result: name, settings,
    metrics of the run (:func:`eigengait.control.metrics.run_metrics`)."""
    from eigengait.control.metrics import run_metrics

    return {"name": entry.name, "summary": entry.summary, "metrics": run_metrics(traj)}


def poincare_options(entry, system, guess: dict) -> dict:
    """Keyword arguments of :class:`~eigengait.orbits.PoincareMap` for a closed loop: the
    controller's integrator settings (tolerances at most 1e-9 / 1e-10). The guess is
    completed in place by the controller's start state."""
    from eigengait.sim import SimOptions

    for key, val in (entry.init(system) if entry.init is not None else {}).items():
        guess.setdefault(key, val)
    if entry.check is not None:
        entry.check(system, guess)
    opts = {k: v for k, v in entry.sim_options.items() if k != "max_events"}
    # Newton needs the map far below its tolerance (1e-10): integrate tightly
    opts.update(rtol=min(float(opts.get("rtol", 1e-9)), 1e-9))
    opts.update(atol=min(float(opts.get("atol", 1e-10)), 1e-10))
    return {"options": SimOptions(**opts)}
