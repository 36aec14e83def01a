"""``eigengait modes``, ``match-mode`` and ``match-design``: the modal analysis on the
command line (see ``docs/modes.md``).

:func:`register` adds the three commands to the subparsers of ``eigengait.cli.main``;
each command function returns ``(payload, text)`` like the other commands there, so
``--json``, the error line ``eigengait: error: ...`` and the exit codes are those of
``main``: bad input (unknown names, malformed numbers, a matrix that is not positive
definite, a repeated eigenvalue) is exit code 2; a matching that does not converge raises
:class:`~eigengait.modes.results.MatchingError` (a ``SimulationError``, exit code 3) whose
message names the best point found.

The helpers of ``eigengait.cli.main`` are imported inside the functions, so ``main`` may
import this module at its top.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from eigengait.cli.common import count_arg, number_arg, out_file, parse_number

_PLOT_EXT = (".png", ".svg", ".pdf")


# -- parsing --------------------------------------------------------------------------------
def _vector(text: str | None, flag: str) -> np.ndarray | None:
    """``"0.5,-1"`` -> ``array([0.5, -1.0])``."""
    from eigengait.cli.common import UsageError

    if text is None:
        return None
    vals = [
        parse_number(v, f"{flag} (comma-separated numbers) {text!r}: each entry")
        for v in text.split(",")
        if v.strip()
    ]
    if not vals:
        raise UsageError(f"{flag}: expected finite comma-separated numbers, got {text!r}")
    return np.array(vals)


def _configs(texts: list[str] | None) -> list[dict[str, float]]:
    """``["q1=0,q2=1;q1=0.1,q2=1"]`` -> one mapping per ``;``-separated configuration."""
    from eigengait.cli.common import UsageError, parse_assignments

    out = []
    for text in texts or ():
        out += [parse_assignments([part], "--configs") for part in text.split(";") if part.strip()]
    if not out:
        raise UsageError(
            "--configs: give at least one configuration, e.g. "
            "--configs 'q1=-0.4,q2=0.4;q1=-0.6,q2=0.6'"
        )
    return out


def _bounds(texts: list[str] | None) -> dict[str, tuple[float | None, float | None]]:
    """``["m_l=0:,k2=1:3"]`` -> ``{"m_l": (0, None), "k2": (1, 3)}``."""
    from eigengait.cli.common import UsageError

    out: dict[str, tuple[float | None, float | None]] = {}
    for text in texts or ():
        for item in filter(None, (s.strip() for s in text.split(","))):
            name, sep, rng = item.partition("=")
            lo, colon, hi = rng.partition(":")
            if not sep or not colon or not name.strip():
                raise UsageError(f"--bounds: expected name=lower:upper, got {item!r}")
            what = f"--bounds: a bound of {name.strip()!r}"
            out[name.strip()] = (
                parse_number(lo, what) if lo.strip() else None,
                parse_number(hi, what) if hi.strip() else None,
            )
    return out


def _check_plot(path: str | None) -> None:
    from eigengait.cli.common import UsageError

    if path and Path(path).suffix.lower() not in _PLOT_EXT:
        raise UsageError(f"--plot: the file must end in .png, .svg or .pdf, got {path!r}")


def _model(args: argparse.Namespace):
    """Build the model and resolve ``--set``, ``--input``, ``--state``."""
    from eigengait.cli.common import build_model_with_values

    system, _, opts, values = build_model_with_values(
        args.name,
        args.option,
        params=("parameter", "--set", args.set),
        inputs=("input", "--input", args.input),
        state=("state", "--state", args.state),
    )
    return system, opts, values["params"], values["inputs"], values["state"]


def _coords(args: argparse.Namespace) -> dict[str, Any]:
    from eigengait.cli.common import UsageError

    if args.task_space and args.stance:
        raise UsageError("give --task-space or --stance, not both")
    return {"task": args.task_space, "stance": args.stance}


# -- commands -------------------------------------------------------------------------------
def cmd_modes(args: argparse.Namespace) -> tuple[dict, str]:
    from eigengait.cli.common import parse_assignments
    from eigengait.modes import ModeOptions, linear_modes, mode_field

    _check_plot(args.plot)
    system, opts, params, inputs, state = _model(args)
    at = parse_assignments(args.at, "--at")
    options = ModeOptions(
        normalize=args.normalize, with_gravity=args.gravity, stiffness=args.stiffness
    )
    target = _vector(args.target, "--target")
    coords = _coords(args)
    res = linear_modes(
        system,
        at,
        params=params,
        inputs=inputs,
        state=state,
        target=target,
        options=options,
        **coords,
    )
    payload = res.to_dict()
    payload["build_options"] = opts
    payload["modes"] = [
        {
            "index": i,
            "eigenvalue": res.eigenvalues[i],
            "omega": res.omega[i],
            "frequency_hz": res.frequency_hz[i],
            "vector": dict(zip(res.component_names, res.eigenvectors[:, i], strict=True)),
        }
        for i in range(res.n)
    ]
    files = {}
    if args.plot:
        names = list(system.mechanics.q[i].name() for i in range(system.mechanics.nq))[-2:]
        center = {
            **{n: system.default_state[system.state_names.index(n)] for n in names},
            **{k: v for k, v in at.items() if k in names},
        }
        axes = {
            n: np.linspace(
                center[n] - args.plot_range, center[n] + args.plot_range, args.plot_points
            )
            for n in names
        }
        field = mode_field(
            system, axes, at, params=params, inputs=inputs, state=state, options=options, **coords
        )
        field.plot(args.plot)
        files["plot"] = str(args.plot)
    payload["files"] = files
    lines = [
        f"{res.model}: linear modes in {res.coordinates} coordinates at "
        + ", ".join(f"{k}={v:.6g}" for k, v in res.configuration.items())
    ]
    for m in payload["modes"]:
        mark = "  (selected)" if m["index"] == res.selected else ""
        vec = ", ".join(f"{k}={v:+.6f}" for k, v in m["vector"].items())
        lines.append(
            f"  mode {m['index'] + 1}: lambda = {m['eigenvalue']:.8g} 1/s^2, "
            f"f = {m['frequency_hz']:.6g} Hz, w = ({vec}){mark}"
        )
    lines += [f"wrote {k}: {v}" for k, v in files.items()]
    return payload, "\n".join(lines)


def cmd_match_mode(args: argparse.Namespace) -> tuple[dict, str]:
    from eigengait.cli.common import parse_assignments
    from eigengait.modes import ModeOptions, match_mode

    _check_plot(args.plot)
    system, opts, params, inputs, state = _model(args)
    target = _vector(args.target, "--target")
    start = parse_assignments(args.start, "--start")
    desired = parse_assignments(args.desired, "--desired") if args.desired else None
    res = match_mode(
        system,
        target,
        start,
        desired=desired,
        params=params,
        inputs=inputs,
        state=state,
        gamma=args.gamma,
        tol=args.tol,
        max_iter=args.max_iter,
        max_step=args.max_step,
        options=ModeOptions(with_gravity=args.gravity),
        **_coords(args),
    )
    payload, files = _payload_and_plot(res, args, opts)
    best = ", ".join(f"{k}={v:.8g}" for k, v in res.best.items())
    text = [
        f"{res.model}: modal matching ({res.form}, {res.coordinates}) {res.status} in "
        f"{res.iterations} iterations, residual |w - w_des| = {res.residual:.3g}",
        f"  configuration: {best}",
        "  mode: ("
        + ", ".join(f"{k}={v:+.8f}" for k, v in zip(res.component_names, res.mode, strict=True))
        + ")",
    ]
    text += [f"wrote {k}: {v}" for k, v in files.items()]
    return payload, "\n".join(text)


def cmd_match_design(args: argparse.Namespace) -> tuple[dict, str]:
    from eigengait.cli.common import parse_assignments
    from eigengait.modes import ModeOptions, match_design

    _check_plot(args.plot)
    system, opts, params, inputs, state = _model(args)
    free = [f.strip() for f in args.free.split(",") if f.strip()]
    configs = _configs(args.configs)
    start = parse_assignments(args.start, "--start")
    desired = None
    if args.desired:
        cols = [_vector(c, "--desired") for c in args.desired.split(";") if c.strip()]
        desired = np.column_stack(cols)
    coords = _coords(args)
    if coords["task"] is None and coords["stance"] is None:
        coords["task"] = "polar"
    res = match_design(
        system,
        free,
        configs,
        desired=desired,
        start=start,
        params=params,
        inputs=inputs,
        state=state,
        bounds=_bounds(args.bounds),
        gamma=args.gamma,
        tol=args.tol,
        max_iter=args.max_iter,
        options=ModeOptions(with_gravity=args.gravity),
        **coords,
    )
    payload, files = _payload_and_plot(res, args, opts)
    text = [
        f"{res.model}: modal dynamics matching ({res.coordinates}) {res.status} in "
        f"{res.iterations} iterations, max eigenvector error {res.max_error:.3g} rad "
        f"over {len(configs)} configurations"
    ]
    text += [
        f"  {k:<10} = {v:.10g}   (start {res.start[k]:.6g})" for k, v in res.parameters.items()
    ]
    text += [f"wrote {k}: {v}" for k, v in files.items()]
    return payload, "\n".join(text)


def _payload_and_plot(res, args: argparse.Namespace, opts: dict) -> tuple[dict, dict]:
    """The JSON payload of a result with its build options, and its ``--plot`` file."""
    payload = res.to_dict()
    payload["build_options"] = opts
    files = {}
    if args.plot:
        res.plot(args.plot)
        files["plot"] = str(args.plot)
    payload["files"] = files
    return payload, files


# -- registration ---------------------------------------------------------------------------
def _common() -> argparse.ArgumentParser:
    from eigengait.cli.common import add_model_arguments

    p = argparse.ArgumentParser(add_help=False)
    add_model_arguments(p, option_help="build option of the model, e.g. gravity=false (repeatable)")
    p.add_argument(
        "--input",
        action="append",
        metavar="U=V,...",
        help="input values (e.g. spring rest positions theta1, theta2)",
    )
    p.add_argument(
        "--state", action="append", metavar="S=V,...", help="other state values (e.g. foot anchors)"
    )
    p.add_argument(
        "--task-space",
        nargs="?",
        const="polar",
        default=None,
        metavar="MAP",
        help="eigenvectors in task coordinates MAP (default polar; or a point such as hip)",
    )
    p.add_argument(
        "--stance",
        metavar="CONTACT[+CONTACT]",
        help="constrained stance pinning these points (artificial coordinates d "
        "for several contacts)",
    )
    p.add_argument(
        "--gravity", action="store_true", help="add the gravity Hessian to the stiffness"
    )
    p.add_argument("--plot", type=out_file, metavar="PNG", help="write a figure (.png, .svg, .pdf)")
    return p


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``modes``, ``match-mode`` and ``match-design`` to ``subparsers`` (the
    subparsers action of ``eigengait.cli.main.build_parser``)."""
    common = _common()
    p = subparsers.add_parser(
        "modes", parents=[common], help="linear modes (eigenvalues, eigenvectors, frequencies)"
    )
    p.add_argument(
        "--at",
        action="append",
        metavar="Q=V,...",
        help="configuration (unset coordinates: the model's default state)",
    )
    p.add_argument("--target", metavar="A,B,...", help="select the mode closest to this")
    p.add_argument(
        "--normalize",
        choices=("unit", "mass"),
        default="unit",
        help="eigenvector normalisation (default unit length)",
    )
    p.add_argument(
        "--stiffness",
        choices=("definite", "semidefinite", "any"),
        default="definite",
        help="required definiteness of K",
    )
    p.add_argument(
        "--plot-range",
        type=number_arg(0, strict_low=True),
        default=0.4,
        metavar="R",
        help="--plot: half width of the grid around --at [rad or m]",
    )
    p.add_argument(
        "--plot-points",
        type=count_arg(2),
        default=21,
        metavar="N",
        help="--plot: grid points per axis",
    )
    p.set_defaults(func=cmd_modes)

    iterate = argparse.ArgumentParser(add_help=False)
    iterate.add_argument(
        "--gamma", type=number_arg(0, strict_low=True), default=1.0, help="step factor"
    )
    iterate.add_argument("--max-iter", type=count_arg(1), default=50, help="iteration limit")

    p = subparsers.add_parser(
        "match-mode",
        parents=[common, iterate],
        help="modal matching: a configuration whose mode points along "
        "--target (eq. 17/18 of the modal matching paper)",
    )
    p.add_argument("--target", required=True, metavar="A,B,...", help="desired mode")
    p.add_argument("--start", action="append", metavar="Q=V,...", help="start configuration")
    p.add_argument(
        "--desired",
        action="append",
        metavar="Q=V,...",
        help="configuration kept in the nullspace (default: the start)",
    )
    p.add_argument(
        "--tol", type=number_arg(0, strict_low=True), default=1e-12, help="tolerance on |w - w_des|"
    )
    p.add_argument(
        "--max-step", type=number_arg(0, strict_low=True), default=0.25, help="largest step entry"
    )
    p.set_defaults(func=cmd_match_mode)

    p = subparsers.add_parser(
        "match-design",
        parents=[common, iterate],
        help="modal dynamics matching: design parameters whose task "
        "eigenvectors match the desired ones (Problem 1)",
    )
    p.add_argument("--free", required=True, metavar="P1,P2", help="free design parameters")
    p.add_argument(
        "--configs",
        action="append",
        metavar="Q=V,..;Q=V,..",
        help="the configuration set, ';' between configurations (repeatable)",
    )
    p.add_argument(
        "--start", action="append", metavar="P=V,...", help="start values of the free parameters"
    )
    p.add_argument(
        "--bounds",
        action="append",
        metavar="P=LO:HI,...",
        help="parameter bounds (either side may be empty)",
    )
    p.add_argument(
        "--desired",
        metavar="A,B;C,D",
        help="desired eigenvectors, ';' between columns (default: the unit "
        "vectors of the task coordinates)",
    )
    p.add_argument(
        "--tol",
        type=number_arg(0, strict_low=True),
        default=1e-12,
        help="tolerance on the largest angle",
    )
    p.set_defaults(func=cmd_match_design)
