"""Composite inertia of the whole robot (members + motors) about world axes.

From Pinocchio: ``crba(model, data, q, Convention.WORLD)`` gives ``data.oYcrb[0]``, the
composite inertia of every moving body expressed in the world frame; the bodies fixed
to the universe (pedestal, motor 1's stator) are in ``model.inertias[0]`` and are added
when ``include_fixed`` is True. The paper's eq. (6) sums all members and all four motors
(motor 1 included), so ``include_fixed=True`` is the default.

Eq. (5): the moment of inertia about an axis parallel to world x through
D1 = (0, y1, z1), and about an axis parallel to world z through D2 = (x2, y2, 0); with
D1 = D2 = origin it is eq. (6). Here the axes pass through ``about_point_m``; the
component of the point along the axis does not matter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError
from cmrobot.rigid.robot import Pose, Robot

__all__ = ["InertiaResult", "composite_inertia", "inertia_about_point", "parse_point"]


@dataclass(frozen=True)
class InertiaResult:
    """Inertia of the robot at one pose.

    Attributes:
        config: Configuration name.
        theta_rad, host_theta_rad: The pose [rad].
        about_point_m: Point the axes pass through [m] (world).
        include_fixed: Whether the bodies fixed to the universe are counted.
        mass_kg: Total mass counted [kg].
        com_m: Centre of mass [m] (world).
        inertia_tensor_kgm2: 3 x 3 inertia tensor about ``about_point_m``, world axes [kg m^2].
    """

    config: str
    theta_rad: np.ndarray
    host_theta_rad: np.ndarray
    about_point_m: np.ndarray
    include_fixed: bool
    mass_kg: float
    com_m: np.ndarray
    inertia_tensor_kgm2: np.ndarray

    @property
    def Jx_kgm2(self) -> float:  # noqa: N802 - the paper's symbol
        """Moment of inertia about the world-x axis through the point [kg m^2]."""
        return float(self.inertia_tensor_kgm2[0, 0])

    @property
    def Jy_kgm2(self) -> float:  # noqa: N802
        """Moment of inertia about the world-y axis through the point [kg m^2]."""
        return float(self.inertia_tensor_kgm2[1, 1])

    @property
    def Jz_kgm2(self) -> float:  # noqa: N802
        """Moment of inertia about the world-z axis through the point [kg m^2]."""
        return float(self.inertia_tensor_kgm2[2, 2])

    def is_physical(self, rtol: float = 1e-12) -> bool:
        """Symmetric, positive semi-definite and satisfying the triangle inequalities."""
        tensor = self.inertia_tensor_kgm2
        eig = np.linalg.eigvalsh(tensor)
        scale = max(1.0, float(np.abs(eig).max()))
        triangle = all(eig[i] + eig[j] >= eig[k] - rtol * scale for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)))
        return bool(np.allclose(tensor, tensor.T, atol=rtol * scale) and eig.min() >= -rtol * scale and triangle)

    def to_dict(self) -> dict:
        """JSON-ready dict (SI units, angles in deg)."""
        return {
            "config": self.config,
            "theta_deg": np.degrees(self.theta_rad).tolist(),
            "host_theta_deg": np.degrees(self.host_theta_rad).tolist(),
            "about_point_m": self.about_point_m.tolist(),
            "include_fixed": self.include_fixed,
            "Jx_kgm2": self.Jx_kgm2,
            "Jy_kgm2": self.Jy_kgm2,
            "Jz_kgm2": self.Jz_kgm2,
            "inertia_tensor_kgm2": self.inertia_tensor_kgm2.tolist(),
            "mass_kg": self.mass_kg,
            "com_m": self.com_m.tolist(),
        }


#: Farthest axis point accepted [m]: at 1e4 m the parallel-axis term m d^2 is 1e10 times
#: the robot's own ~10 kg m^2, beyond which double precision keeps nothing of the latter.
MAX_AXIS_DISTANCE_M = 1.0e4


def parse_point(point) -> np.ndarray:
    """A finite 3-vector [m] or InputError naming the value."""
    try:
        p = np.asarray(point, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError(f"axis point {point!r} must be three numbers x,y,z in m") from exc
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"axis point {point!r} must be three finite numbers x,y,z in m (no NaN/inf)")
    if np.abs(p).max() > MAX_AXIS_DISTANCE_M:
        raise InputError(f"axis point {p.tolist()} m is more than {MAX_AXIS_DISTANCE_M:g} m from the origin; "
                         "a moment of inertia about so distant an axis loses every digit of the robot's own (and "
                         "overflows beyond ~1e150 m): give a point near the robot")
    return p


def inertia_about_point(mass_kg, com_m, inertia_com_kgm2, point_m) -> np.ndarray:
    """Parallel-axis theorem: tensor about ``point_m`` from the tensor about the COM.

    Vectorised over leading axes of ``mass_kg`` (...,), ``com_m`` (..., 3) and
    ``inertia_com_kgm2`` (..., 3, 3).
    """
    d = np.asarray(com_m) - np.asarray(point_m)
    m = np.asarray(mass_kg)[..., None, None]
    dd = np.einsum("...i,...j->...ij", d, d)
    eye = np.eye(3) * np.einsum("...i,...i->...", d, d)[..., None, None]
    return np.asarray(inertia_com_kgm2) + m * (eye - dd)


def fixed_inertia(robot: Robot) -> pin.Inertia:
    """Spatial inertia of the bodies fixed to the universe (world frame)."""
    return robot.model.inertias[0]


def composite_inertia(
    robot: Robot, pose: Pose | None = None, *, theta_rad=None, host: bool = False, about_point_m=(0.0, 0.0, 0.0), include_fixed: bool = True
) -> InertiaResult:
    """Inertia of the whole robot at a pose (give ``pose`` or ``theta_rad`` [rad])."""
    point = parse_point(about_point_m)
    if pose is None:
        if theta_rad is None:
            raise InputError("give a pose or theta_rad")
        pose = robot.solve(theta_rad, host=host)
    data = robot.model.createData()
    pin.crba(robot.model, data, pose.q, pin.Convention.WORLD)
    total = data.oYcrb[0]
    if include_fixed:
        total = total + fixed_inertia(robot)
    tensor = inertia_about_point(total.mass, total.lever, total.inertia, point)
    return InertiaResult(
        robot.config, pose.theta_rad, pose.host_theta_rad, point, include_fixed,
        float(total.mass), np.array(total.lever), 0.5 * (tensor + tensor.T),
    )
