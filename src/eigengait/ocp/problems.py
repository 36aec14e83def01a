"""Named OCP problems for ``eigengait ocp PROBLEM`` and ``eigengait ocp list``.

A problem is a function ``run(**settings) -> ProblemResult`` with default settings; the
CLI passes ``--set key=value`` (numbers are parsed) and ``--jumps N`` (as ``jumps``).

Other modules add problems with :func:`register_problem`, e.g. (7b: NMPC / stability)::

    from eigengait.ocp.problems import ProblemResult, register_problem

    def _run(horizon=20):
        ...                                   # solve, then
        return ProblemResult(summary={...}, solution=sol)   # sol optional

    register_problem("nmpc_slip", _run, "RTI NMPC closed loop on slip", horizon=20)

Registration is by import. The lookup (:func:`problem_names`, :func:`get_problem`)
imports the modules in ``PROVIDERS`` first, when they exist: ``eigengait.ocp.nmpc`` and
``eigengait.ocp.stability`` (7b: call ``register_problem`` at module level there, or in
a module they import) and this one. A provider that fails to import is skipped silently
only if it does not exist; any other import error propagates.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field

from eigengait.errors import ModelError, unknown_name


@dataclass(frozen=True)
class ProblemResult:
    """What a named problem returns: a JSON-able ``summary`` and optionally the
    :class:`~eigengait.ocp.OCPSolution` (plotted by ``--plot``)."""

    summary: dict
    solution: object | None = None
    plot: Callable[[str], str] | None = None  # figure writer (default: plot_solution)


@dataclass(frozen=True)
class ProblemSpec:
    name: str
    run: Callable[..., ProblemResult]
    description: str
    defaults: dict = field(default_factory=dict)


_REGISTRY: dict[str, ProblemSpec] = {}
# modules imported on the first lookup so that their register_problem calls run
PROVIDERS = ("eigengait.ocp.problems", "eigengait.ocp.nmpc", "eigengait.ocp.stability")


def register_problem(
    name: str, run: Callable[..., ProblemResult], description: str, **defaults
) -> None:
    """Add a named problem (``defaults``: its settings and their default values)."""
    if not name.isidentifier():
        raise ModelError(f"problem name {name!r} must be an identifier")
    _REGISTRY[name] = ProblemSpec(name, run, description, dict(defaults))


def _load() -> None:
    for mod in PROVIDERS:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as err:
            if err.name != mod:
                raise


def problem_names() -> tuple[str, ...]:
    _load()
    return tuple(sorted(_REGISTRY))


def get_problem(name: str) -> ProblemSpec:
    _load()
    if name not in _REGISTRY:
        raise unknown_name("problem", name, sorted(_REGISTRY))
    return _REGISTRY[name]


def run_problem(name: str, **settings) -> ProblemResult:
    """Run the named problem with ``settings`` overriding its defaults (unknown settings
    are a ModelError listing the valid ones)."""
    spec = get_problem(name)
    for key in settings:
        if key not in spec.defaults:
            raise unknown_name(f"setting of problem {name!r}", key, spec.defaults)
    return spec.run(**{**spec.defaults, **settings})


# -- the problems of issue 7 ----------------------------------------------------------
def _tutorial(method="multiple_shooting", solver="sqpmethod", intervals=30):
    from eigengait.ocp.tutorial import BOOK_ITERATIONS, solve_tutorial

    sol = solve_tutorial(method, solver=solver, intervals=int(intervals))
    return ProblemResult({**sol.as_dict(), "book_iterations": BOOK_ITERATIONS.get(method)}, sol)


def _periodic_slip(height=1.0, speed=5.0, c_leg=200.0, method="multiple_shooting"):
    from eigengait.ocp.gaits import solve_periodic_slip

    sol, res, floq = solve_periodic_slip(method=method, height=height, speed=speed, c_leg=c_leg)
    return ProblemResult(
        {**sol.as_dict(), "resimulation": res.as_dict(), "floquet": floq.as_dict()}, sol
    )


def _jumping(
    jumps=1,
    alpha="constant",
    method="multiple_shooting",
    stance_intervals=20,
    flight_intervals=10,
    first_stance_intervals=40,
):
    from eigengait.ocp.jumping import JumpSetup, jump_summary, solve_jumping

    setup = JumpSetup(
        int(jumps), alpha, int(stance_intervals), int(flight_intervals), int(first_stance_intervals)
    )
    from eigengait.ocp.plots import plot_jumping

    sol = solve_jumping(setup, method=method)
    summary = jump_summary(sol)
    return ProblemResult(
        {**sol.as_dict(), **summary}, sol, lambda path: plot_jumping(sol, path, summary=summary)
    )


register_problem(
    "tutorial",
    _tutorial,
    "spec M1 tutorial: min int x^2+u^2, xd=(1+x)x+u (single vs multiple shooting)",
    method="multiple_shooting",
    solver="sqpmethod",
    intervals=30,
)
register_problem(
    "periodic_slip",
    _periodic_slip,
    "energy-optimal periodic gait of a damped, thrust-actuated SLIP with Floquet multipliers",
    height=1.0,
    speed=5.0,
    c_leg=200.0,
    method="multiple_shooting",
)
register_problem(
    "jumping_leg",
    _jumping,
    "Stratmann et al. 2017: max height after N jumps (rigid ground, modal bang-bang reference)",
    jumps=1,
    alpha="constant",
    method="multiple_shooting",
    stance_intervals=20,
    flight_intervals=10,
    first_stance_intervals=40,
)


def _flipflop(steps=3, boxed=0, tors_sign=-1, optimise=0, evaluations=60):
    from eigengait.ocp.flipflop import optimise_design, printed_start_box, solve_periodic_flipflop

    res = solve_periodic_flipflop(
        params={"tors_sign": float(tors_sign)},
        start_box=printed_start_box() if boxed else None,
        steps=int(steps),
    )
    summary = res.as_dict()
    if optimise:
        opt = optimise_design(res, max_evaluations=int(evaluations), steps=int(steps))
        summary["stability"] = opt.as_dict()
    return ProblemResult(summary, res.solution)


register_problem(
    "flipflop",
    _flipflop,
    "Mombaur's flip-flop (spec B5): periodic OCP at the chapter's design (boxed=1: x(0) "
    "within the printed digits), 9 x 9 monodromy spectrum, optionally (optimise=1) the "
    "outer Nelder-Mead loop re-solving the OCP per trial",
    steps=3,
    boxed=0,
    tors_sign=-1,
    optimise=0,
    evaluations=60,
)


def parse_setting(text: str) -> tuple[str, object]:
    """``"key=value"`` -> ``(key, number or string)``."""
    if "=" not in text:
        raise ModelError(f"--set expects KEY=VALUE, got {text!r}")
    key, val = text.split("=", 1)
    try:
        num = float(val)
        return key.strip(), int(num) if num.is_integer() and "." not in val else num
    except ValueError:
        return key.strip(), val.strip()
