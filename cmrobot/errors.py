"""The project's exception tree.

Every error carries the offending values in its attributes and says, in its message,
what was found, what is allowed and how to fix it. Errors raised by Pinocchio, the XML
parsers, xacro or SciPy are re-raised as one of these, with the original chained.

    CMRobotError
    ├── ParameterError     unknown / non-positive / non-finite model parameter
    ├── ModelError         malformed URDF or Xacro, unknown joint, frame or configuration
    ├── ClosureError       the kinematic loops could not be closed
    ├── WorkspaceError     angles outside the configuration's workspace, NaN angles
    ├── KinematicsError    inverse kinematics target unreachable
    ├── InputError         other bad user input (grid sizes, file paths, options)
    ├── MechanismError     a beam frame that is still a mechanism (raised by the FEM bridge)
    └── ViewerError        the Meshcat server could not be started or misbehaved
"""

from __future__ import annotations


class CMRobotError(Exception):
    """Base class of every error raised by cmrobot."""


class ParameterError(CMRobotError, ValueError):
    """A model parameter is unknown, non-finite or outside its allowed range."""


class ModelError(CMRobotError):
    """A model description (URDF, Xacro, configuration name, frame or joint) is invalid."""


class ClosureError(CMRobotError):
    """The closed-loop kinematics did not converge.

    Attributes:
        residual_m: Largest closure gap left [m] (or [rad] for joint couplings).
        theta_rad: The actuated angles that were asked for [rad].
    """

    def __init__(self, message: str, residual_m: float, theta_rad) -> None:
        super().__init__(message)
        self.residual_m = float(residual_m)
        self.theta_rad = tuple(float(t) for t in theta_rad)


class WorkspaceError(CMRobotError, ValueError):
    """Angles outside the workspace, or not finite."""


class KinematicsError(CMRobotError):
    """An inverse-kinematics target cannot be reached."""


class InputError(CMRobotError, ValueError):
    """Any other invalid user input (grid size, output path, option value)."""


class MechanismError(CMRobotError):
    """A structural model has zero-stiffness modes (it is still a mechanism)."""


class ViewerError(CMRobotError, RuntimeError):
    """The Meshcat server could not be started, or reported an unexpected address."""
