"""The robot object: a Pinocchio model with its loops, actuation and workspace."""

from __future__ import annotations

import re
import threading
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from cmrobot.errors import ModelError, WorkspaceError
from cmrobot.rigid.closure import ClosureSolver, ClosureState
from cmrobot.rigid.spec import ClosureSpec, ModelSpec
from cmrobot.rigid.workspace import Workspace

__all__ = ["Pose", "Robot"]

#: Frame names that are named points of the paper (A1..A13, B*, C*, D*, H, I, J).
POINT_NAME = re.compile(r"^(A\d{1,2}|B\d|C\d|D\d|H|I|J)$")


@dataclass(frozen=True)
class Pose:
    """A closed pose.

    Attributes:
        config: Configuration name.
        theta_rad: This configuration's motor angles theta1..theta4 [rad].
        host_theta_rad: The same pose in host (configuration A) angles [rad].
        q: Full Pinocchio configuration [rad].
        residual_m: Largest closure gap [m].
        iterations: Newton corrections the solve needed.
        state: The closure solver's continuation state at this pose (what ``guess=pose``
            continues from), None for a pose made by hand.
    """

    config: str
    theta_rad: np.ndarray
    host_theta_rad: np.ndarray
    q: np.ndarray = field(repr=False)
    residual_m: float = 0.0
    iterations: int = 0
    state: ClosureState | None = field(default=None, repr=False, compare=False)

    def is_closed(self, tol_m: float = 1e-10) -> bool:
        """True when every loop gap is within ``tol_m`` [m]."""
        return self.residual_m <= tol_m


class Robot:
    """A (possibly closed-loop) robot loaded in Pinocchio.

    Use :func:`cmrobot.load` or :func:`cmrobot.load_urdf` to make one.

    Attributes:
        config: ``"A"``-``"D"`` for the CM robot, else the URDF's robot name.
        params: The resolved parameters (CM robot; empty for a generic URDF).
        urdf: The URDF text of the model (a property: filled in on first use).
        model, data: Pinocchio model and this thread's Pinocchio data (one per thread).
        spec: Declared closures, actuators and host map.
        closures: The loop cuts and couplings (:class:`~cmrobot.rigid.spec.ClosureSpec`).
        constraint_models: Pinocchio ``PointAnchorConstraintModel`` of every point cut.
        actuated_joints: Joint names of theta1..thetaN, in order.
        workspace: The configuration's :class:`~cmrobot.rigid.workspace.Workspace`.
        solver: The closure solver (stateless between calls; per-thread Pinocchio data).
        payload: The box fixed to the gripper (already part of ``model``), or None.

    A robot keeps no state between calls: :meth:`solve` is a function of its arguments, and
    every method that runs Pinocchio uses this thread's data, so one robot may serve many
    threads at once.
    """

    def __init__(self, model: pin.Model, spec: ModelSpec, workspace: Workspace, *, urdf: str | Callable[[], str],
                 params: dict | None = None, tol_m: float = 1e-10, payload=None):
        self._urdf = urdf
        self.model = model
        self._local = threading.local()
        self.spec = spec
        self.config = spec.config or model.name
        self.params = dict(params or {})
        self.payload = payload
        self.closures: tuple[ClosureSpec, ...] = spec.closures
        self.actuated_joints = tuple(a.joint for a in spec.actuators)
        self.workspace = workspace
        self.solver = ClosureSolver(model, self.closures, self.actuated_joints, tol_m=tol_m)
        self.constraint_models = self.solver.constraint_models

    @property
    def urdf(self) -> str:
        """The URDF text of the model (a CM robot's is filled in on first use, without Xacro)."""
        if callable(self._urdf):
            self._urdf = self._urdf()
        return self._urdf

    @property
    def data(self) -> pin.Data:
        """This thread's Pinocchio data (``pin.Data`` is not thread-safe: each thread has its own)."""
        try:
            return self._local.data
        except AttributeError:
            data = self._local.data = self.model.createData()
            return data

    def copy(self) -> Robot:
        """A robot sharing this one's (read-only) model, spec, workspace and URDF, with its
        own closure solver (not needed for threads: a robot may be shared by them)."""
        return Robot(self.model, self.spec, self.workspace, urdf=self._urdf, params=self.params, tol_m=self.solver.tol_m,
                     payload=self.payload)

    def __repr__(self) -> str:
        return f"Robot(config={self.config!r}, nq={self.model.nq}, closures={len(self.closures)}, actuated={self.actuated_joints})"

    # -- poses ----------------------------------------------------------------------------
    def solve(self, theta_rad, *, host: bool = False, check_workspace: bool = True,
              guess: Pose | ClosureState | np.ndarray | None = None) -> Pose:
        """Close the loops at motor angles (or host angles with ``host=True``) [rad].

        A function of its arguments only: the same angles and ``guess`` give the same pose,
        bit for bit, whatever was solved before and in whichever thread.

        Args:
            theta_rad: Motor angles (or host angles) [rad].
            host: ``theta_rad`` are host (configuration A) angles.
            check_workspace: Refuse angles outside the workspace.
            guess: Where to start: a previous :class:`Pose` (a sweep's warm start: continue
                from it), its ``state``, or a configuration vector ``q``; default the closed
                neutral configuration (a cold start, the same for every call).

        Raises:
            WorkspaceError: angles outside the workspace or not finite.
            ClosureError: the loops could not be closed.
        """
        try:
            theta = np.asarray(theta_rad, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise WorkspaceError(f"angles {theta_rad!r} must be {len(self.actuated_joints)} numbers [rad]") from exc
        if check_workspace:
            theta = self.workspace.check(theta, host=host)
        elif host:
            theta = self.workspace.from_host(theta)
        if isinstance(guess, Pose):
            guess = guess.q if guess.state is None else guess.state
        result = self.solver.solve(theta, guess=guess)
        return Pose(self.config, theta, self.workspace.to_host(theta), result.q, result.residual_m, result.iterations,
                    result.state)

    def joint_values(self, pose: Pose) -> dict[str, float]:
        """Joint name -> angle [rad] for every one-DOF joint of the model."""
        out = {}
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.nq == 1:
                out[self.model.names[j]] = float(pose.q[joint.idx_q])
        return out

    def point_names(self) -> list[str]:
        """The paper's named points present in this model, sorted A, B, C, D, H, I, J."""
        names = [f.name for f in self.model.frames if POINT_NAME.match(f.name)]
        return sorted(set(names), key=lambda n: (n[0], int(n[1:]) if n[1:].isdigit() else 0))

    def frame_positions(self, pose: Pose, names=None) -> dict[str, np.ndarray]:
        """World positions [m] of frames ``names`` (default: the named points)."""
        names = self.point_names() if names is None else list(names)
        pin.framesForwardKinematics(self.model, self.data, pose.q)
        out = {}
        for name in names:
            if not self.model.existFrame(name):
                raise ModelError(f"frame {name!r} is not in the model; named points are: {', '.join(self.point_names())}")
            out[name] = self.data.oMf[self.model.getFrameId(name)].translation.copy()
        return out

    def frame_placement(self, pose: Pose, name: str) -> pin.SE3:
        """World placement of frame ``name`` at ``pose``."""
        self.frame_positions(pose, [name])
        return self.data.oMf[self.model.getFrameId(name)].copy()

    def motor_positions(self, pose: Pose) -> dict[str, np.ndarray]:
        """World positions [m] of the motor + reducer bodies at ``pose``."""
        motors = [a.motor for a in self.spec.actuators if a.motor]
        return self.frame_positions(pose, motors)

    def end_effector(self, pose: Pose, frame: str = "A13") -> tuple[np.ndarray, float]:
        """Position [m] of the end point and the gripper yaw about world z [rad]."""
        position = self.frame_positions(pose, [frame])[frame]
        grip = "gripper" if self.model.existFrame("gripper") else frame
        rotation = self.data.oMf[self.model.getFrameId(grip)].rotation
        return position, float(np.arctan2(rotation[1, 0], rotation[0, 0]))
