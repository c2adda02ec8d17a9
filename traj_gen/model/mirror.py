"""The mirror image of a motion about the robot's sagittal (x-z) plane.

A robot whose legs come in pairs at opposite lateral offsets, each pair alike (links, joint
signs and limits), and whose bounds are alike on both sides, is its own mirror image; so is
the ground, friction being isotropic in the cone and the 4-sided pyramid alike. The mirror
of a motion that satisfies the dynamics, contact and friction of one problem therefore
satisfies those of the mirrored problem: y, the roll phi and the yaw psi change sign (the
pitch coordinates do not), the legs of each pair trade places with their joints and feet,
and the ground forces' lateral component changes sign. A right turn's mirror is a left
turn of the same angle, from the mirrored start state.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from traj_gen.model.description import BASE_COORDINATES, LegSpec, RobotDescription
from traj_gen.trajectory import Trajectory

FLIPPED = ("y", "phi", "psi")  # the base coordinates the mirror negates


@dataclass(frozen=True)
class MirrorMap:
    """Index maps (new i takes old order[i]) and signs of the mirror of one robot."""

    coordinates: tuple[int, ...]
    signs: tuple[float, ...]
    joints: tuple[int, ...]
    feet: tuple[int, ...]

    @classmethod
    def of(cls, desc: RobotDescription) -> MirrorMap | None:
        """The robot's mirror map, or None when the robot is not its own mirror image."""
        partner = _leg_partners(desc.legs)
        if partner is None or not _bounds_symmetric(desc, partner):
            return None
        coords, joints, feet = list(desc.coordinates), [], []
        names = {leg.name: leg for leg in desc.legs}
        order: list[int] = list(range(len(BASE_COORDINATES)))
        joint_index = {j.name: i for i, j in enumerate(desc.joints)}
        for leg in desc.legs:
            other = names[partner[leg.name]]
            order.extend(coords.index(ll.coordinate) for ll in other.links)
            joints.extend(joint_index[ll.joint.name] for ll in other.links)
            feet.append(desc.legs.index(other))
        signs = tuple(-1.0 if c in FLIPPED else 1.0 for c in coords)
        return cls(tuple(order), signs, tuple(joints), tuple(feet))

    def states(self, a: np.ndarray) -> np.ndarray:
        """(M, nq) coordinates, rates or accelerations of the mirrored motion."""
        return np.asarray(a, dtype=float)[:, list(self.coordinates)] * np.asarray(self.signs)

    def trajectory(self, traj: Trajectory, odd_fields: tuple[str, ...] = ()) -> Trajectory:
        """The mirror of ``traj``: its samples, torques, forces and contact flags
        mirrored, the request fields or extras ``odd_fields`` (a turn's angle) negated. Its
        solver point, if any, is kept without its multipliers and marked to be written
        through this map (optimize/trajectory_start.py); its extras (per-foot slacks that
        a written start recomputes anyway) are dropped."""
        request = dict(traj.request)
        extras = dict(request.get("extras") or {})
        for name in odd_fields:
            for where in (request, extras):
                if isinstance(where.get(name), (int, float)):
                    where[name] = -float(where[name])
        if extras:
            request["extras"] = extras
        feet = list(self.feet)
        grf = np.asarray(traj.grf, dtype=float)[:, feet, :] * np.array([1.0, -1.0, 1.0])
        return replace(traj, q=self.states(traj.q), dq=self.states(traj.dq),
                       ddq=self.states(traj.ddq),
                       tau=np.asarray(traj.tau, dtype=float)[:, list(self.joints)], grf=grf,
                       in_contact=np.asarray(traj.in_contact)[:, feet],
                       slipping=np.asarray(traj.slipping)[:, feet], request=request,
                       extras={}, source_path="",
                       point=None if traj.point is None else replace(
                           traj.point, lam_x=None, lam_g=None, mirror=self))


def _alike(a: LegSpec, b: LegSpec) -> bool:
    if len(a.links) != len(b.links):
        return False
    return all(la.link.mass == lb.link.mass and la.link.length == lb.link.length
               and la.link.radius == lb.link.radius
               and la.joint.flexion_sign == lb.joint.flexion_sign
               and la.joint.limit == lb.joint.limit
               and la.joint.limit_reference == lb.joint.limit_reference
               for la, lb in zip(a.links, b.links, strict=True))


def _leg_partners(legs: tuple[LegSpec, ...]) -> dict[str, str] | None:
    """Each leg's mirror partner (itself on the centre line), or None when one has none."""
    partner: dict[str, str] = {}
    for leg in legs:
        match = [o for o in legs if abs(o.lateral_offset + leg.lateral_offset) < 1e-12
                 and _alike(leg, o)]
        if not match:
            return None
        partner[leg.name] = match[0].name
    return partner


def _bounds_symmetric(desc: RobotDescription, partner: dict[str, str]) -> bool:
    bounds = desc.bounds
    for c in FLIPPED:
        if c in bounds and abs(bounds[c][0] + bounds[c][1]) > 1e-12:
            return False
    names = {leg.name: leg for leg in desc.legs}
    for leg in desc.legs:
        for la, lb in zip(leg.links, names[partner[leg.name]].links, strict=True):
            if bounds.get(la.coordinate) != bounds.get(lb.coordinate):
                return False
    return True
