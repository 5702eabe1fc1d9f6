"""Workspace of a configuration: bounds, membership, host <-> motor angles, grids.

The paper's workspace (Section V.B) is a box in the *host* angles (configuration A's
motor angles): thetaA2 in [-7.49, 37.40] deg, thetaA3 in [18.03, 70] deg. Configurations
B-D drive the forearm from near the frame, so their motor angle is absolute,
theta3 = thetaA3 + theta2, and the same end-effector workspace is the *sheared* set
{theta3 - theta2 in [18.03, 70] deg} inside the box [-7.49, 37.40] x [10.54, 107.40] deg
the paper quotes. In D the gripper is driven through a bevel gear, theta4 = thetaA4/ratio.
Every configuration's motor angles are ``host_map @ host`` (rad per rad).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cmrobot.errors import InputError, WorkspaceError

__all__ = ["PAPER_HOST_LIMITS_DEG", "Workspace", "WorkspaceGrid"]

#: Host-angle limits [deg] of theta1..theta4: yaw, big arm, forearm (relative), gripper.
PAPER_HOST_LIMITS_DEG = np.array([[-180.0, 180.0], [-7.49, 37.40], [18.03, 70.0], [-60.0, 60.0]])

#: Largest grid (points per axis) accepted before asking for chunking explicitly.
MAX_GRID_POINTS = 4001


@dataclass(frozen=True)
class WorkspaceGrid:
    """A grid over (theta2, theta3) with theta1 and theta4 fixed.

    Attributes:
        kind: ``"host"`` (axes are theta2, host thetaA3) or ``"motor"`` (axes are this
            configuration's theta2, theta3: the paper's box, points outside masked).
        axis2_rad, axis3_rad: Grid axes [rad], shapes (n2,), (n3,).
        theta_rad: Motor angles at every node [rad], shape (n2, n3, 4).
        host_theta_rad: Host angles at every node [rad], shape (n2, n3, 4).
        inside: True where the node is in the workspace, shape (n2, n3).
    """

    kind: str
    axis2_rad: np.ndarray
    axis3_rad: np.ndarray
    theta_rad: np.ndarray
    host_theta_rad: np.ndarray
    inside: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        """(n2, n3)."""
        return self.inside.shape

    def serpentine(self) -> list[tuple[int, int]]:
        """Node indices in boustrophedon order (neighbours follow each other), inside only."""
        order = []
        n2, n3 = self.shape
        for i in range(n2):
            cols = range(n3) if i % 2 == 0 else range(n3 - 1, -1, -1)
            order.extend((i, j) for j in cols if self.inside[i, j])
        return order


@dataclass(frozen=True)
class Workspace:
    """Bounds and angle maps of one configuration.

    Attributes:
        config: Configuration name (or the URDF's name for a generic robot).
        host_lower_rad, host_upper_rad: Box of the host angles [rad].
        host_map: Motor angles = ``host_map @ host angles`` (square, rad per rad).
        joint_names: The actuated joints, in theta order.
    """

    config: str
    host_lower_rad: np.ndarray
    host_upper_rad: np.ndarray
    host_map: np.ndarray
    joint_names: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "_host_inverse_t", np.linalg.inv(self.host_map).T.copy())

    @property
    def size(self) -> int:
        """Number of actuated angles."""
        return len(self.joint_names)

    def to_host(self, theta_rad) -> np.ndarray:
        """Host angles [rad] of motor angles ``theta_rad`` (last axis = theta index)."""
        return np.asarray(theta_rad, float) @ self._host_inverse_t

    def from_host(self, host_rad) -> np.ndarray:
        """Motor angles [rad] of host angles ``host_rad`` (last axis = theta index)."""
        return np.asarray(host_rad, float) @ self.host_map.T

    def motor_box_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounding box of the motor angles [rad] (the paper's Section V.B ranges)."""
        pos, neg = np.clip(self.host_map, 0, None), np.clip(self.host_map, None, 0)
        lower = pos @ self.host_lower_rad + neg @ self.host_upper_rad
        upper = pos @ self.host_upper_rad + neg @ self.host_lower_rad
        return lower, upper

    def contains(self, theta_rad, *, host: bool = False, tol_rad: float = 1e-12) -> np.ndarray | bool:
        """Whether angles [rad] are inside (vectorised over leading axes)."""
        theta = np.asarray(theta_rad, float)
        h = theta if host else self.to_host(theta)
        inside = np.all((h >= self.host_lower_rad - tol_rad) & (h <= self.host_upper_rad + tol_rad), axis=-1)
        inside &= np.all(np.isfinite(theta), axis=-1)
        return bool(inside) if inside.ndim == 0 else inside

    def check(self, theta_rad, *, host: bool = False) -> np.ndarray:
        """Return the motor angles [rad] of ``theta_rad`` or raise WorkspaceError.

        Args:
            theta_rad: Angles [rad], length ``size``.
            host: The angles are host (configuration A) angles.
        """
        theta = np.asarray(theta_rad, dtype=float).reshape(-1)
        kind = "host angles" if host else "motor angles"
        if theta.shape != (self.size,):
            raise WorkspaceError(f"expected {self.size} {kind} ({', '.join(self.joint_names)}), got {theta.size}")
        if not np.all(np.isfinite(theta)):
            raise WorkspaceError(f"{kind} must be finite, got {theta.tolist()} rad")
        h = theta if host else self.to_host(theta)
        bad = [i for i in range(self.size) if not (self.host_lower_rad[i] - 1e-12 <= h[i] <= self.host_upper_rad[i] + 1e-12)]
        if bad:
            lines = "; ".join(
                f"host theta{i + 1} = {np.degrees(h[i]):.4f} deg not in "
                f"[{np.degrees(self.host_lower_rad[i]):.2f}, {np.degrees(self.host_upper_rad[i]):.2f}] deg"
                for i in bad
            )
            raise WorkspaceError(
                f"configuration {self.config}: {kind} {np.round(np.degrees(theta), 6).tolist()} deg are outside "
                f"the workspace ({lines}). For B-D the motor angle theta3 = thetaA3 + theta2 (absolute); "
                f"give configuration A's angles with host=True (CLI: --host)."
            )
        return self.from_host(h) if host else theta

    def grid(self, n2: int = 101, n3: int | None = None, kind: str = "host", theta1_rad: float = 0.0, theta4_rad: float = 0.0) -> WorkspaceGrid:
        """Regular grid over (theta2, theta3) at fixed theta1, theta4 [rad] (host values).

        Args:
            n2, n3: Points per axis (>= 2); ``n3`` defaults to ``n2``.
            kind: ``"host"``: axes theta2 x host thetaA3 (every node inside);
                ``"motor"``: axes theta2 x theta3 of this configuration over its motor box,
                nodes outside the workspace masked.
        """
        n3 = n2 if n3 is None else n3
        for name, n in (("n2", n2), ("n3", n3)):
            if not isinstance(n, (int, np.integer)) or n < 2:
                raise InputError(f"grid size {name} = {n!r} must be an integer >= 2")
            if n > MAX_GRID_POINTS:
                raise InputError(
                    f"grid size {name} = {n} exceeds {MAX_GRID_POINTS} points per axis "
                    f"({n2 * n3 * 4 * 8 * 2 / 1e9:.1f} GB for the angle arrays alone); use a smaller grid"
                )
        if kind not in ("host", "motor"):
            raise InputError(f"grid kind {kind!r} must be 'host' or 'motor'")
        if kind == "host":
            ax2 = np.linspace(self.host_lower_rad[1], self.host_upper_rad[1], n2)
            ax3 = np.linspace(self.host_lower_rad[2], self.host_upper_rad[2], n3)
            host = np.zeros((n2, n3, self.size))
            host[..., 0], host[..., 3] = theta1_rad, theta4_rad
            host[..., 1], host[..., 2] = ax2[:, None], ax3[None, :]
            theta = self.from_host(host)
        else:
            lower, upper = self.motor_box_rad()
            ax2 = np.linspace(lower[1], upper[1], n2)
            ax3 = np.linspace(lower[2], upper[2], n3)
            theta = np.zeros((n2, n3, self.size))
            theta[..., 1], theta[..., 2] = ax2[:, None], ax3[None, :]
            theta[..., 0] = (self.host_map @ np.array([theta1_rad, 0, 0, theta4_rad]))[0]
            theta[..., 3] = (self.host_map @ np.array([theta1_rad, 0, 0, theta4_rad]))[3]
            host = self.to_host(theta)
        inside = self.contains(host, host=True)
        return WorkspaceGrid(kind, ax2, ax3, theta, host, np.asarray(inside))
