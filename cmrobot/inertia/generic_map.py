"""Inertia map of any URDF robot over two of its joints (the others held at 0)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError, ModelError
from cmrobot.inertia.composite import fixed_inertia, inertia_about_point, parse_point
from cmrobot.progress import progress_bar
from cmrobot.rigid.robot import Robot
from cmrobot.rigid.workspace import MAX_GRID_POINTS

__all__ = ["JointGridMap", "joint_grid_map"]


@dataclass(frozen=True)
class JointGridMap:
    """Jx, Jz [kg m^2] of a robot over a grid of two joints' angles [rad]."""

    robot_name: str
    joints: tuple[str, str]
    axis1_rad: np.ndarray
    axis2_rad: np.ndarray
    Jx_kgm2: np.ndarray
    Jz_kgm2: np.ndarray
    about_point_m: np.ndarray


def joint_grid_map(robot: Robot, joints, n: int = 51, *, about_point_m=(0.0, 0.0, 0.0), progress: bool | None = None) -> JointGridMap:
    """Sweep two joints of ``robot`` over their limits (n points each, other joints at 0).

    Raises:
        ModelError: unknown joint (lists the valid ones) or a joint without finite limits.
        InputError: grid size < 2.
    """
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise InputError(f"grid size {n!r} must be an integer >= 2")
    if n > MAX_GRID_POINTS:
        raise InputError(f"grid size {n} exceeds {MAX_GRID_POINTS} points per axis ({n * n} crba calls, "
                         f"{3 * n * n * 8 / 1e9:.1f} GB of output); use a smaller grid")
    joints = list(joints)
    if len(joints) != 2 or len(set(joints)) != 2:
        raise InputError(f"joints {joints} must be two different joints (one per axis of the map)")
    model = robot.model
    valid = [model.names[j] for j in range(1, model.njoints)]
    idx = []
    for name in joints:
        if not model.existJointName(name):
            raise ModelError(f"joint {name!r} is not in {robot.config}; joints are: {', '.join(valid)}")
        joint = model.joints[model.getJointId(name)]
        if joint.nq != 1:
            raise ModelError(f"joint {name!r} has {joint.nq} coordinates; choose a revolute or prismatic joint")
        idx.append(joint.idx_q)
    lo, hi = model.lowerPositionLimit[idx], model.upperPositionLimit[idx]
    if not np.all(np.isfinite(lo) & np.isfinite(hi)) or np.any(lo >= hi):
        raise ModelError(f"joints {list(joints)} need finite limits to be swept, got {lo} .. {hi}")
    ax1, ax2 = np.linspace(lo[0], hi[0], n), np.linspace(lo[1], hi[1], n)
    point = parse_point(about_point_m)
    data = model.createData()
    q = pin.neutral(model)
    jx, jz = np.empty((n, n)), np.empty((n, n))
    fixed = fixed_inertia(robot)
    with progress_bar(total=n, desc=f"inertia map {robot.config}", unit="row", enabled=progress) as bar:
        for i in range(n):
            q[idx[0]] = ax1[i]
            for j in range(n):
                q[idx[1]] = ax2[j]
                pin.crba(model, data, q, pin.Convention.WORLD)
                y = data.oYcrb[0] + fixed
                tensor = inertia_about_point(y.mass, y.lever, y.inertia, point)
                jx[i, j], jz[i, j] = tensor[0, 0], tensor[2, 2]
            bar.update(1)
    return JointGridMap(robot.config, tuple(joints), ax1, ax2, jx, jz, point)
