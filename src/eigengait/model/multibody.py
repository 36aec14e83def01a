"""Planar multibody trees in CasADi: kinematics, mass matrix, bias forces, energies.

A tree is built from frames. A :class:`Frame` is a pose in the sagittal plane: an origin
``(x, z)`` and an orientation angle ``theta`` (counter-clockwise from the world x axis
for vectors given in the frame), all SX expressions in the generalized coordinates
``q``. Joints make child frames:

* :meth:`Frame.revolute` rotates about the frame origin by an angle expression, relative
  to the parent (default) or absolute (world angle, as the jumping leg of the Oja paper
  measures link angles from the vertical);
* :meth:`Frame.prismatic` slides along a unit axis of the parent;
* :meth:`Frame.translate` is a rigid offset.

A joint angle can be any expression of the coordinates, which is how linear kinematic
couplings enter (pulley ``q3 = q2 - q1`` of the eigenmodes paper eq. 9, belt
``q3 = beta (q2 - q1)`` and ``q4 = -q3`` of its pantograph leg).

Bodies attach to frames with mass, centre of mass (in the frame) and central inertia.
The dynamics follow from the Lagrangian: ``M(q) = sum m Jv^T Jv + I Jw^T Jw``, bias
``h(q, qd) = (dM/dq qd) qd - dT/dq + dV_g/dq`` so that ``M qdd + h = Q``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from eigengait.errors import ModelError


def rot(theta) -> ca.SX:
    """2x2 rotation matrix of the sagittal plane (x forward, z up)."""
    c, s = ca.cos(theta), ca.sin(theta)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


@dataclass(frozen=True, eq=False)
class Frame:
    """A planar pose ``(origin, theta)`` given as expressions of the coordinates.

    ``parent`` and ``joint`` record how the frame was made (``"translate"``,
    ``"revolute"``, ``"prismatic"``, ``"base"``; ``None`` for the world), so that the tree
    can be rebuilt outside CasADi (the MuJoCo export, :mod:`eigengait.sim.mujoco_export`).
    Frames compare by identity.
    """

    origin: ca.SX  # 2x1
    theta: ca.SX  # scalar
    parent: Frame | None = None
    joint: str | None = None
    axis: tuple = ()  # prismatic: the unit axis in the parent frame

    def point(self, local: Sequence) -> ca.SX:
        """World position of a point given in this frame."""
        return self.origin + rot(self.theta) @ ca.vertcat(*local)

    def translate(self, local: Sequence) -> Frame:
        return Frame(self.point(local), self.theta, self, "translate")

    def revolute(self, angle, *, absolute: bool = False) -> Frame:
        return Frame(self.origin, angle if absolute else self.theta + angle, self, "revolute")

    def prismatic(self, displacement, axis: Sequence = (0.0, -1.0)) -> Frame:
        ax = ca.vertcat(*axis)
        return Frame(
            self.origin + rot(self.theta) @ ax * displacement,
            self.theta,
            self,
            "prismatic",
            tuple(float(a) for a in axis),
        )


@dataclass(frozen=True)
class Body:
    name: str
    frame: Frame
    mass: ca.SX
    com: tuple
    inertia: ca.SX  # about the centre of mass


class PlanarMultibody:
    """A planar tree of rigid bodies over generalized coordinates ``q``.

    Parameters
    ----------
    q:
        Column of SX symbols, the independent generalized coordinates (``nq``).
    qd:
        Their velocities (``nq`` symbols).
    gravity:
        Gravitational acceleration (expression), acting along ``-z``.
    """

    def __init__(self, q: ca.SX, qd: ca.SX, *, gravity=9.81) -> None:
        if q.shape != qd.shape or q.shape[1] != 1:
            raise ModelError(
                f"q and qd must be columns of equal size, got {q.shape} and {qd.shape}"
            )
        self.q, self.qd, self.gravity = q, qd, gravity
        self.bodies: list[Body] = []
        self.points: dict[str, ca.SX] = {}
        self.point_frames: dict[str, tuple[Frame, tuple]] = {}
        self.world = Frame(ca.SX.zeros(2, 1), ca.SX(0))
        self.base_coordinates: dict[Frame, tuple] = {}

    def floating_base(self, x=None, z=None, pitch=None) -> Frame:
        """Planar floating base: give the coordinate expressions for ``x``, ``z`` and
        ``pitch``; any left ``None`` is locked at zero."""
        frame = Frame(
            ca.vertcat(0 if x is None else x, 0 if z is None else z),
            ca.SX(0) if pitch is None else ca.SX(pitch),
            self.world,
            "base",
        )
        self.base_coordinates[frame] = (x, z, pitch)
        return frame

    def add_body(
        self, name: str, frame: Frame, *, mass, com: Sequence = (0.0, 0.0), inertia=0.0
    ) -> Body:
        body = Body(name, frame, ca.SX(mass), tuple(com), ca.SX(inertia))
        self.bodies.append(body)
        return body

    def add_point(self, name: str, frame: Frame, local: Sequence = (0.0, 0.0)) -> ca.SX:
        self.points[name] = frame.point(local)
        self.point_frames[name] = (frame, tuple(local))
        return self.points[name]

    # -- kinematics ---------------------------------------------------------------------
    def position(self, name: str) -> ca.SX:
        return self.points[name]

    def jacobian(self, name: str) -> ca.SX:
        return ca.jacobian(self.points[name], self.q)

    def velocity(self, name: str) -> ca.SX:
        return self.jacobian(name) @ self.qd

    def com_position(self) -> ca.SX:
        total = sum(b.mass for b in self.bodies)
        return sum(b.mass * b.frame.point(b.com) for b in self.bodies) / total

    def total_mass(self) -> ca.SX:
        return sum(b.mass for b in self.bodies)

    # -- dynamics -----------------------------------------------------------------------
    def mass_matrix(self) -> ca.SX:
        nq = self.q.numel()
        M = ca.SX.zeros(nq, nq)
        for b in self.bodies:
            Jv = ca.jacobian(b.frame.point(b.com), self.q)
            Jw = ca.jacobian(b.frame.theta, self.q)
            M += b.mass * (Jv.T @ Jv) + b.inertia * (Jw.T @ Jw)
        return ca.simplify(M) if nq <= 3 else M

    def kinetic_energy(self) -> ca.SX:
        return 0.5 * self.qd.T @ self.mass_matrix() @ self.qd

    def gravity_potential(self) -> ca.SX:
        return sum(b.mass * self.gravity * b.frame.point(b.com)[1] for b in self.bodies)

    def bias(self, potential=0) -> ca.SX:
        """``h(q, qd) = C(q, qd) qd + dV/dq`` with ``V`` gravity plus ``potential``."""
        M = self.mass_matrix()
        T = 0.5 * self.qd.T @ M @ self.qd
        Mqd = M @ self.qd
        coriolis = ca.jacobian(Mqd, self.q) @ self.qd - ca.gradient(T, self.q)
        V = self.gravity_potential() + potential
        return coriolis + ca.gradient(V, self.q)
