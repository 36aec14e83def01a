"""Capture points and N-step capture regions of the Linear Inverted Pendulum (LIP), the
velocity-based stability margins of Pratt and Tedrake ("Velocity-Based Stability Margins
for Fast Bipedal Walking", Fast Motions in Biomechanics and Robotics, 2006).

A biped is *N-step capturable* when it can come to rest in N steps or fewer (the
chapter's Definitions 7-12). With the centre of mass (CoM) at constant height ``h`` above
a point or short foot, the sagittal dynamics are ``xdd = w^2 (x - p)`` with ``w =
sqrt(g / h)`` and ``p`` the centre of pressure (CoP), and everything follows in closed form:

* :func:`lip_state`: the CoM position and velocity after time ``t`` (eqs. 14-15);
* :func:`capture_point`: where to put the CoP to stop, ``x + v / w`` (eq. 13);
  :func:`pendulum_capture_distance`: the same for a constant-length pendulum (eq. 10);
* :func:`steps_to_stop`: the velocity at each step by the energy balance of eq. 18 and the
  number of steps to a stop;
* :func:`capture_margins`: the N-step capturability margins ``d_N`` (the largest distance
  of the capture point from the stance CoP that can still be stopped in N steps) for a
  foot of half length ``d``, a largest step ``l_max`` and a shortest swing ``t_swing``;
* :func:`capture_region`: the N-step capture region of the first step (an interval of
  foot placements on the sagittal line) from a given CoM state.

The margins follow from the capture point's own dynamics, ``xi' = w (xi - p)``: with the
CoP held at the foot edge nearest to it, the capture point's offset ``r`` from the foot
grows as ``(|r| - d) e^{w t} + d``; a step moves the foot by at most ``l_max``. Hence
``d_0 = d`` and ``d_N = (d_{N-1} + l_max - d) e^{-w t_swing} + d`` (the chapter defines
the regions by this recursion and estimates them with the LIP; the closed form is the
LIP's, written out here). The regions grow with N towards the limit ``d_inf = d + l_max /
(e^{w t_swing} - 1)``: a biped whose capture point lies further from its foot falls
whatever it does (it is in the Basin of Fall of Definition 2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eigengait.errors import ModelError
from eigengait.serialize import compact_repr

G = 9.81


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ModelError(f"{name} must be a positive finite number, got {value!r}")
    return value


def _nonnegative(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value >= 0):
        raise ModelError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


def omega(h: float, g: float = G) -> float:
    """The LIP's time constant ``w = sqrt(g / h)`` [1/s]."""
    return math.sqrt(_positive("g", g) / _positive("h", h))


def lip_state(x0, v0, t, *, h: float, g: float = G):
    """CoM position and velocity relative to a fixed CoP after time ``t`` (eqs. 14-15):
    ``x = C0 e^{wt} + C1 e^{-wt}``, ``v = D0 e^{wt} + D1 e^{-wt}``. Broadcasts."""
    w = omega(h, g)
    x0, v0, t = np.asarray(x0, float), np.asarray(v0, float), np.asarray(t, float)
    c0, c1 = 0.5 * (x0 + v0 / w), 0.5 * (x0 - v0 / w)
    ep, em = np.exp(w * t), np.exp(-w * t)
    return c0 * ep + c1 * em, w * (c0 * ep - c1 * em)


def capture_point(x, v, *, h: float, g: float = G):
    """The LIP capture point ``x + v sqrt(h / g)`` (eq. 13: the CoP that brings the CoM to
    rest above it), in the same frame as ``x``."""
    return np.asarray(x, float) + np.asarray(v, float) / omega(h, g)


def pendulum_capture_distance(v, *, h0: float, g: float = G):
    """The capture distance of a constant-length inverted pendulum whose CoM is at height
    ``h0`` above the ground projection, moving at ``v`` (eq. 10): ``v sqrt(h0/g +
    v^2/(4 g^2))``."""
    v = np.asarray(v, float)
    return np.abs(v) * np.sqrt(_positive("h0", h0) / g + v**2 / (4 * g**2))


def steps_to_stop(
    v0: float,
    *,
    r_step: float,
    r_accel: float = 0.0,
    h: float,
    g: float = G,
    max_steps: int = 100,
) -> tuple[int | None, np.ndarray]:
    """The step-to-step velocities of eq. 18, ``v_{n+1}^2 = v_n^2 - (g/h) r_step^2 + (g/h)
    r_accel^2``, from ``v0`` [m/s] with step length ``r_step`` (CoM projection to the new
    CoP) and ``r_accel`` (trailing CoP to the CoM projection at the exchange of support).
    Returns ``(n, v)``: the number of steps after which the biped can stop (its capture
    distance ``v sqrt(h/g)`` fits in one more step), or ``None`` when it never slows down
    (``r_step <= r_accel``) or needs more than ``max_steps``; ``v`` the velocities."""
    _nonnegative("r_step", r_step)
    _nonnegative("r_accel", r_accel)
    w2 = omega(h, g) ** 2
    vs = [abs(float(v0))]
    for n in range(max_steps + 1):
        if vs[-1] / math.sqrt(w2) <= r_step:  # the next step reaches the capture point
            return n + 1, np.array(vs)
        nxt = vs[-1] ** 2 - w2 * r_step**2 + w2 * r_accel**2
        if r_step <= r_accel:
            return None, np.array(vs)
        vs.append(math.sqrt(max(nxt, 0.0)))
    return None, np.array(vs)


@dataclass(frozen=True)
class CaptureMargins:
    """The N-step capturability margins ``d[N]`` [m] (``d[0]``: the foot's half length) of
    a LIP with step length at most ``l_max`` and swing time at least ``t_swing``, and their
    limit ``d_inf``."""

    __repr__ = compact_repr

    h: float
    foot: float
    l_max: float
    t_swing: float
    d: np.ndarray
    d_inf: float

    def steps_needed(self, offset: float) -> int | None:
        """The fewest steps that stop a biped whose capture point lies ``offset`` [m] from
        its stance CoP (``None``: not capturable in ``len(d) - 1`` steps)."""
        hit = np.flatnonzero(np.abs(offset) <= self.d + 1e-15)
        return int(hit[0]) if hit.size else None


def capture_margins(
    *, h: float, foot: float, l_max: float, t_swing: float, n: int = 10, g: float = G
) -> CaptureMargins:
    """The N-step capturability margins of the LIP for ``N = 0 .. n`` (see the module
    docstring): ``d_0 = foot``, ``d_N = (d_{N-1} + l_max - foot) e^{-w t_swing} + foot``."""
    foot, l_max = _nonnegative("foot", foot), _nonnegative("l_max", l_max)
    t_swing = _positive("t_swing", t_swing)
    if n < 0:
        raise ModelError(f"n must be >= 0, got {n}")
    decay = math.exp(-omega(h, g) * t_swing)
    d = [foot]
    for _ in range(n):
        d.append((d[-1] + l_max - foot) * decay + foot)
    d_inf = foot + l_max * decay / (1 - decay)
    return CaptureMargins(float(h), foot, l_max, t_swing, np.array(d), d_inf)


def capture_region(
    x: float,
    v: float,
    *,
    n: int,
    h: float,
    foot: float,
    l_max: float,
    t_swing: float,
    g: float = G,
) -> tuple[float, float] | None:
    """The N-step capture region of the first step: the interval of foot placements
    ``p`` [m] (in the frame of the stance CoP at 0) reachable after the swing time
    (``|p| <= l_max``) from which the biped can stop in ``n - 1`` further steps, for the
    CoM at ``x`` moving at ``v`` now. ``None`` when it is empty (the biped is not
    n-step capturable). The CoP is held at the stance foot's edge nearest the capture
    point during the swing."""
    if n < 1:
        raise ModelError(f"capture_region: n must be >= 1 (a step), got {n}")
    margins = capture_margins(h=h, foot=foot, l_max=l_max, t_swing=t_swing, n=n - 1, g=g)
    w = omega(h, g)
    xi = float(capture_point(x, v, h=h, g=g))
    edge = math.copysign(min(abs(xi), foot), xi)
    xi_t = edge + (xi - edge) * math.exp(w * t_swing)
    lo, hi = max(xi_t - margins.d[-1], -l_max), min(xi_t + margins.d[-1], l_max)
    return (lo, hi) if lo <= hi else None


__all__ = [
    "CaptureMargins",
    "capture_margins",
    "capture_point",
    "capture_region",
    "lip_state",
    "omega",
    "pendulum_capture_distance",
    "steps_to_stop",
]
