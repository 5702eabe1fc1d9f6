"""Composite inertia at many poses in one call (the batch service endpoint's computation).

The poses are closed as one sweep from the solver's cold start
(:func:`cmrobot.rigid.closure.close_sequence_placed`: the tangent predictor, verified in one
vectorised pass of the batched kinematics, Newton only where it is not closed), then every
body's inertia is turned to the world with the placements of that same pass (those of the
configurations whose closure was verified; :class:`cmrobot.rigid.batch.BatchFramePositions`
again only for poses Newton closed) and moved to ``about_point_m`` by the parallel-axis
theorem, all poses in one numpy pass. The tensors equal
the single-pose :func:`cmrobot.inertia.composite.composite_inertia` of the same angles to
round-off (tested to 1e-12 relative). A pose outside the workspace (or one whose loops do
not close) is reported in ``errors`` by its index, NaN in the arrays; the others are answered.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import ClosureError, InputError, WorkspaceError
from cmrobot.inertia.composite import fixed_inertia, parse_point
from cmrobot.inertia.maps import _tensor_about
from cmrobot.rigid.batch import BatchFramePositions
from cmrobot.rigid.closure import PlacedSweep, close_sequence_placed
from cmrobot.rigid.robot import Robot

__all__ = ["MAX_BATCH_POSES", "InertiaBatch", "batch_angles", "inertia_batch"]

#: Most poses of one batch (about 0.6 s of CPU, 10 MB of answer at most).
MAX_BATCH_POSES = 100_000


@dataclass(frozen=True)
class InertiaBatch:
    """Composite inertia at a batch of poses (NaN at the poses named in ``errors``).

    Attributes:
        config: Configuration name.
        theta_rad: Motor angles of each pose [rad], (k, 4).
        host_theta_rad: The same poses as host (configuration A) angles [rad], (k, 4).
        inertia_tensor_kgm2: Inertia tensor about ``about_point_m``, world axes [kg m^2], (k, 3, 3).
        com_m: Centre of mass [m], (k, 3).
        mass_kg: Mass counted [kg] (the same at every pose).
        closure_residual_m: Largest loop-closure gap of the sweep [m].
        errors: ``((index, message), ...)`` of the poses not answered.
        about_point_m: Point the axes pass through [m].
        include_fixed: Bodies fixed to the universe counted.
    """

    config: str
    theta_rad: np.ndarray
    host_theta_rad: np.ndarray
    inertia_tensor_kgm2: np.ndarray
    com_m: np.ndarray
    mass_kg: float
    closure_residual_m: float
    errors: tuple
    about_point_m: np.ndarray
    include_fixed: bool


def batch_angles(robot: Robot, theta_rad, *, host: bool, max_poses: int = MAX_BATCH_POSES) -> tuple[np.ndarray, np.ndarray]:
    """``(motor, host)`` angles [rad] of a batch of 1..``max_poses`` poses, (k, n) each.

    Raises:
        InputError: a batch of the wrong shape or size, or non-finite angles.
    """
    n = len(robot.actuated_joints)
    try:
        theta = np.asarray(theta_rad, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(f"theta_rad must be a list of poses of {n} numbers [rad] each") from exc
    if theta.ndim != 2 or theta.shape[1] != n or not 1 <= theta.shape[0] <= max_poses:
        raise InputError(f"theta_rad has shape {theta.shape}; give 1..{max_poses} poses of {n} angles [rad] each")
    if not np.all(np.isfinite(theta)):
        raise InputError("theta_rad must be finite numbers [rad]")
    ws = robot.workspace
    return (ws.from_host(theta), theta) if host else (theta, ws.to_host(theta))


def _close(robot: Robot, thetas: np.ndarray) -> tuple[PlacedSweep, list]:
    """The poses closed as one sweep (with the placements of the verified configurations;
    pose by pose, without placements, if the sweep fails) and the ``(index, message)`` of the
    poses that do not close (NaN configurations)."""
    try:
        return close_sequence_placed(robot.solver, thetas), []
    except ClosureError:
        pass
    qs, worst, failed = np.full((len(thetas), robot.model.nq), np.nan), 0.0, []
    for i, theta in enumerate(thetas):
        try:
            result = robot.solver.solve(theta)
        except ClosureError as exc:
            failed.append((i, str(exc)))
            continue
        qs[i], worst = result.q, max(worst, result.residual_m)
    return PlacedSweep(qs, worst, None, None), failed


def inertia_batch(robot: Robot, theta_rad, *, host: bool = False, about_point_m=(0.0, 0.0, 0.0),
                  include_fixed: bool = True) -> InertiaBatch:
    """Composite inertia of ``robot`` at every pose of ``theta_rad`` (module docstring).

    Args:
        robot: A CM robot configuration.
        theta_rad: Poses, (k, 4) motor angles [rad] (host angles with ``host=True``), 1..:data:`MAX_BATCH_POSES`.
        host: The angles are host (configuration A) angles.
        about_point_m: Point the axes pass through [m].
        include_fixed: Count the bodies fixed to the universe (default True, as
            :func:`~cmrobot.inertia.composite.composite_inertia` and the service do).

    Raises:
        InputError: a batch of the wrong shape or size, non-finite angles or a bad point.
    """
    point = parse_point(about_point_m)
    theta, host_theta = batch_angles(robot, theta_rad, host=host)
    inside = np.asarray(robot.workspace.contains(theta), bool).reshape(-1)
    errors = []
    for i in np.flatnonzero(~inside):
        try:
            robot.workspace.check(theta[i])
        except WorkspaceError as exc:
            errors.append((int(i), str(exc)))
    index = np.flatnonzero(inside)
    tensor, com = np.full((len(theta), 3, 3), np.nan), np.full((len(theta), 3), np.nan)
    mass, worst = float("nan"), 0.0
    if index.size:
        sweep, failed = _close(robot, theta[index])
        errors += [(int(index[i]), message) for i, message in failed]
        worst = sweep.worst_gap_m
        ok = np.all(np.isfinite(sweep.q), axis=1)
        where = index[ok]
        if where.size:
            closed_all = sweep.rotation is not None and bool(ok.all())  # the sweep's placements: one per pose
            placements = (sweep.rotation, sweep.origin) if closed_all else None
            mass, com[where], tensor[where] = _inertia_about(robot, sweep.q[ok], point, include_fixed, placements)
    errors.sort()
    return InertiaBatch(robot.config, theta, host_theta, tensor, com, mass, worst, tuple(errors), point, bool(include_fixed))


def _inertia_about(robot: Robot, qs: np.ndarray, point: np.ndarray, include_fixed: bool,
                   placements: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, np.ndarray, np.ndarray]:
    """``(mass [kg], com [m] (k, 3), tensor about point [kg m^2] (k, 3, 3))`` of configurations ``qs``:
    every body's inertia turned to the world (``placements``, the world rotation and origin of every
    joint's body at ``qs``, or :class:`~cmrobot.rigid.batch.BatchFramePositions`, one numpy pass over
    the poses) and moved to the point (parallel axes), summed; Pinocchio's CRBA pose by pose where
    the model is not all revolute joints."""
    model = robot.model
    kinematics = BatchFramePositions(model, []) if placements is None else None
    if kinematics is not None and not kinematics.supported:
        spatial = _spatial_inertias(robot, qs)
        if include_fixed:
            spatial += fixed_inertia(robot).matrix()
        return float(spatial[0, 0, 0]), _com(spatial), _tensor_about(spatial, point)
    rotation, origin = kinematics.joint_placements(qs) if placements is None else placements  # (njoints, k, 3, 3), (njoints, k, 3); 0: the universe
    bodies = range(model.njoints)
    masses = np.array([model.inertias[j].mass for j in bodies])
    levers = np.array([model.inertias[j].lever for j in bodies])
    local = np.array([model.inertias[j].inertia for j in bodies])
    if not include_fixed:  # the universe's bodies count nothing (no copy of the placements without them)
        masses[0], local[0] = 0.0, 0.0
    x = origin + np.einsum("bkij,bj->bki", rotation, levers, optimize=True)  # every body's centre of mass, world [m]
    turned = _turned_inertias(rotation, local)
    d = np.swapaxes(x - point, 0, 1)  # (k, bodies, 3)
    dd = (np.swapaxes(d, 1, 2) * masses) @ d  # sum of m d d^T
    tensor = turned + np.eye(3) * np.trace(dd, axis1=1, axis2=2)[:, None, None] - dd
    mass = float(masses.sum())
    return mass, (masses @ np.swapaxes(x, 0, 1)) / mass, tensor


def _turned_inertias(rotation: np.ndarray, local: np.ndarray) -> np.ndarray:
    """``sum over bodies of R_b I_b R_b^T`` [kg m^2] (k, 3, 3) of the bodies' inertias about their
    centres of mass ``local`` (bodies, 3, 3), turned by their world rotations (bodies, k, 3, 3).

    With each I_b = sum_a lambda_ba v_ba v_ba^T (its principal axes, any sign of lambda), the sum
    is sum_(b,a) lambda_ba u u^T with u = R_b v_ba: one BLAS product per body for the u, laid
    out one contiguous row of poses per (component, body, axis), then six weighted sums over
    the 3 x bodies axes (the tensor is symmetric; einsum's own loop, which a second BLAS thread
    does not slow down) -- no stacked 3 x 3 products. Equal to the direct R I R^T to round-off
    (1e-16 relative: the principal axes hold I to it)."""
    n_bodies, n = rotation.shape[:2]
    weight, principal = np.linalg.eigh(local)  # (bodies, 3), (bodies, 3, 3): I = V diag(weight) V^T
    u = np.empty((3, n_bodies, 3, n))  # u[i, b, a, k]: component i of R_b v_ba at pose k
    for body in range(n_bodies):
        u[:, body] = np.moveaxis((rotation[body].reshape(-1, 3) @ principal[body]).reshape(n, 3, 3), 0, -1)
    u = u.reshape(3, 3 * n_bodies, n)
    weight = weight.reshape(-1)
    turned = np.empty((n, 3, 3))
    for i in range(3):
        for m in range(i, 3):
            turned[:, i, m] = turned[:, m, i] = np.einsum("k,kn,kn->n", weight, u[i], u[m])  # numpy's loop, not BLAS
    return turned


def _com(spatial: np.ndarray) -> np.ndarray:
    """Centre of mass [m] of spatial inertias (k, 6, 6) at the origin (Pinocchio's layout)."""
    return np.stack([spatial[:, 5, 1], spatial[:, 3, 2], spatial[:, 4, 0]], axis=1) / spatial[:, :1, 0]


def _spatial_inertias(robot: Robot, qs: np.ndarray) -> np.ndarray:
    """The composite spatial inertia at the world origin of each configuration, (k, 6, 6)."""
    model, data = robot.model, robot.solver.data
    crba, world = pin.crba, pin.Convention.WORLD
    composite = data.oYcrb  # after crba(WORLD): [0] is the composite inertia at the world origin
    out = np.empty((len(qs), 6, 6))
    for k, q in enumerate(qs):
        crba(model, data, q, world)
        out[k] = composite[0].matrix()
    return out
