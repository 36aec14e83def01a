"""The fixed points printed in the modal matching paper (Lakatos and Albu-Schaeffer, RA-L
2016, captions of Figs. 8 and 9) and our closed-loop fixed point in the same coordinates.

The captions print ``chi*`` with eight entries and no legend. READING (inferred, the paper
does not state it): ``chi = (x_b, z_b, q_hip, q_knee, xd_b, zd_b, qd_hip, qd_knee)``, the
state of the leg of Fig. 2 at the takeoff section with

* ``x_b``: horizontal hip position, ``0`` because the return map removes the translation
  (the section coordinate is measured from the hip at takeoff);
* ``z_b``: vertical hip position from an unprinted datum; ``-0.02 m`` fits the hip 2 cm
  below its height with the leg stretched (our reading of the datum, an ASSUMPTION);
* ``q_hip``: thigh angle from the downward vertical, positive backward (the trunk does not
  rotate, so this is the hip angle), the sign convention of :mod:`eigengait.robots.
  jumping_leg`;
* ``q_knee``: the knee angle *relative* to the thigh (``q2 - q1`` in the jumping leg's
  absolute angles); the paper's leg bends it negatively (knee behind the leg axis), ours
  positively (knee in front, the leg of Stratmann et al. 2017): a mirrored knee;
* ``xd_b, zd_b``: hip velocity [m/s]; ``qd_hip, qd_knee``: joint rates [rad/s].

The reading is checked quantitatively by :func:`check_reading`: with the foot on the
ground at takeoff the hip velocity is ``(dq_b/dq_j) qd_j``, so the joint entries alone
predict the *direction* of the hip velocity (the segment length cancels); with the
relative knee it agrees with ``atan2(xd_b, zd_b)`` of the printed entries to 0.03 rad
(Fig. 8) and 0.01 rad (Fig. 9), with an absolute knee angle it misses by 0.18-0.19 rad.
The magnitude then implies a segment length of about 0.089 m (the jumping leg: 0.08 m).

The paper prints no simulation parameters (masses, lengths, stiffness, gains, threshold,
switching amplitude, desired takeoff angle; footnote 4 names only the solver and the
compliant contact model), so the digits of ``chi*`` are not a target: the comparison is
of the structure (signs, the leg extending along its axis, the size of the shift under
the +-10 % model error; :func:`structure`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import casadi as ca
import numpy as np

from eigengait.control.modal_jumping_model import stance_leg_model
from eigengait.errors import ModelError
from eigengait.model.hybrid import HybridSystem

#: name, unit, meaning of the entries of ``chi`` (our reading of the captions).
PAPER_COORDINATES = (
    ("x_b", "m", "horizontal hip position (0: translation removed at the section)"),
    ("z_b", "m", "vertical hip position, from the stretched-leg height (assumed datum)"),
    ("q_hip", "rad", "thigh angle from the downward vertical, backward +"),
    ("q_knee", "rad", "knee angle relative to the thigh"),
    ("xd_b", "m/s", "horizontal hip velocity"),
    ("zd_b", "m/s", "vertical hip velocity"),
    ("qd_hip", "rad/s", "hip rate"),
    ("qd_knee", "rad/s", "knee rate"),
)
#: ``chi*`` as printed: Fig. 8 (nominal controller model) and Fig. 9 (controller model
#: stiffness and trunk inertia off by 10 %, alternating signs).
PAPER_FIXED_POINTS = {
    "Fig. 8": (0.0, -0.02, 0.77, -0.89, 0.64, 1.41, -19.55, 40.48),
    "Fig. 9": (0.0, -0.02, 0.78, -0.90, 0.68, 1.45, -19.68, 41.34),
}


def to_paper_coordinates(state: Mapping[str, float], system: HybridSystem) -> np.ndarray:
    """A takeoff state of the jumping leg (or its closed loop; names -> values) in the
    paper's coordinates (:data:`PAPER_COORDINATES`): ``x_b`` measured from the hip at
    the section (0), ``z_b = x_b2 - (l_1 + l_2)``, ``q_knee = q2 - q1``."""
    need = ("x_b2", "q1", "q2", "x_b1d", "x_b2d", "q1d", "q2d")
    missing = [n for n in need if n not in state]
    if missing:
        raise ModelError(f"to_paper_coordinates: the state lacks {missing}")
    p = dict(zip(system.parameter_names, system.parameter_vector(), strict=True))
    s = {n: float(state[n]) for n in need}
    return np.array(
        [
            0.0,
            s["x_b2"] - (p["l_1"] + p["l_2"]),
            s["q1"],
            s["q2"] - s["q1"],
            s["x_b1d"],
            s["x_b2d"],
            s["q1d"],
            s["q2d"] - s["q1d"],
        ]
    )


@dataclass(frozen=True)
class ReadingCheck:
    """What the joint entries of a printed ``chi`` imply on our leg's kinematics.

    ``velocity_angle``: ``atan2(xd_b, zd_b)`` of the printed velocity;
    ``joint_velocity_angle``: the direction of ``(dq_b/dq_j) qd_j`` with the relative
    knee reading; ``absolute_reading_angle``: the same if ``q_knee`` were an absolute
    shank angle; ``segment_length``: the equal segment length that gives the printed
    speed; ``hip_height``: the hip above the foot with that length.
    """

    velocity_angle: float
    joint_velocity_angle: float
    absolute_reading_angle: float
    segment_length: float
    hip_height: float


def check_reading(chi, plant: HybridSystem) -> ReadingCheck:
    """Check the reading of ``chi`` (8 entries) with the stance kinematics of ``plant``
    (the jumping leg; its segments must be of equal length so that the direction does
    not depend on the length)."""
    chi = np.asarray(chi, dtype=float).ravel()
    if chi.size != len(PAPER_COORDINATES):
        raise ModelError(f"chi must have {len(PAPER_COORDINATES)} entries, got {chi.size}")
    p = dict(zip(plant.parameter_names, plant.parameter_vector(), strict=True))
    if p["l_1"] != p["l_2"]:
        raise ModelError("check_reading needs equal segment lengths l_1 = l_2")
    model = stance_leg_model(plant)
    qd = ca.SX.sym("qd", 2)
    # the leg vector is foot - hip symbolically; x_b1, x_b2 cancel only numerically
    hip_v = ca.Function(
        "hip_v", [plant.x, qd, plant.p], [model.base_jacobian @ qd, model.leg]
    ).expand()
    names = plant.state_names
    _, _, hip, knee, xd, zd, hipd, kneed = chi

    def direction(q, rates):
        x = np.zeros(len(names))
        x[names.index("q1")], x[names.index("q2")] = q
        v, leg = (np.array(a).ravel() for a in hip_v(x, rates, plant.parameter_vector()))
        return v, leg

    v_rel, leg = direction([hip, hip + knee], [hipd, hipd + kneed])
    v_abs, _ = direction([hip, knee], [hipd, kneed])
    scale = np.hypot(xd, zd) / np.linalg.norm(v_rel)
    return ReadingCheck(
        velocity_angle=float(np.arctan2(xd, zd)),
        joint_velocity_angle=float(np.arctan2(v_rel[0], v_rel[1])),
        absolute_reading_angle=float(np.arctan2(v_abs[0], v_abs[1])),
        segment_length=float(p["l_1"] * scale),
        hip_height=float(-leg[1] * scale),
    )


@dataclass(frozen=True)
class Structure:
    """Features of a takeoff fixed point that do not depend on the unprinted parameters.

    ``rate_ratio``: ``qd_hip / qd_knee`` (``-1/2`` for a leg extending exactly along its
    axis between equal segments); ``leg_axis``: hip-to-foot angle ``q_hip + q_knee/2``
    from the downward vertical, backward +; ``takeoff_angle``: ``atan2(xd_b, zd_b)``;
    ``signs_agree``: ``z_b < 0`` (leg still bent), ``xd_b, zd_b > 0`` (forward and up),
    knee extending (``qd_knee`` against ``q_knee``), hip rate against the knee rate.
    """

    rate_ratio: float
    leg_axis: float
    takeoff_angle: float
    signs_agree: bool


def structure(chi) -> Structure:
    """:class:`Structure` of a fixed point in the paper's coordinates."""
    _, z, hip, knee, xd, zd, hipd, kneed = np.asarray(chi, dtype=float).ravel()
    signs = z < 0 and xd > 0 and zd > 0 and kneed * knee < 0 and hipd * kneed < 0
    return Structure(
        rate_ratio=float(hipd / kneed),
        leg_axis=float(hip + knee / 2),
        takeoff_angle=float(np.arctan2(xd, zd)),
        signs_agree=bool(signs),
    )


def relative_shift(chi_a, chi_b) -> float:
    """Size of the fixed-point shift from ``chi_a`` to ``chi_b`` (Fig. 8 to Fig. 9): the
    largest of ``|delta| / |chi_a|`` over the pairs (joint angles), (hip velocity), (joint
    rates), so that an entry near zero does not blow the ratio up (``x_b = 0`` and the
    2-digit ``z_b`` excluded)."""
    a, b = (np.asarray(c, dtype=float).ravel() for c in (chi_a, chi_b))
    groups = (slice(2, 4), slice(4, 6), slice(6, 8))
    return float(max(np.linalg.norm(b[g] - a[g]) / np.linalg.norm(a[g]) for g in groups))
