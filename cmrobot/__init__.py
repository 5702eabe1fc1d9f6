"""cmrobot: rigid-flexible analysis of controllable-mechanism (CM) palletizing robots.

The rigid layer: parametric Xacro/URDF models of configurations A-D, loaded in Pinocchio
with their kinematic loops closed exactly, the workspace, forward/inverse kinematics and
the composite inertia. SI units; angles in rad in the API.
"""

from .build import CONFIGURATIONS, compile_urdf
from .errors import (
    ClosureError,
    CMRobotError,
    InputError,
    KinematicsError,
    MechanismError,
    ModelError,
    ParameterError,
    ViewerError,
    WorkspaceError,
)
from .kinematics import forward_kinematics, inverse_kinematics
from .loader import load, load_urdf
from .params import PARAMETERS, default_params, resolve_params
from .robot import Pose, Robot
from .spec import ClosureSpec
from .workspace import Workspace, WorkspaceGrid

__all__ = [
    "CMRobotError",
    "CONFIGURATIONS",
    "ClosureError",
    "ClosureSpec",
    "InputError",
    "KinematicsError",
    "MechanismError",
    "ModelError",
    "PARAMETERS",
    "ParameterError",
    "Pose",
    "Robot",
    "ViewerError",
    "Workspace",
    "WorkspaceError",
    "WorkspaceGrid",
    "compile_urdf",
    "default_params",
    "forward_kinematics",
    "inverse_kinematics",
    "load",
    "load_urdf",
    "resolve_params",
]
