"""The rigid layer: parametric Xacro models of configurations A-D loaded in Pinocchio,
their kinematic loops closed exactly, the workspace and forward/inverse kinematics.
SI units; angles in rad."""

from cmrobot.rigid.build import CONFIGURATIONS, compile_urdf
from cmrobot.rigid.kinematics import EndPoint, forward_kinematics, inverse_kinematics
from cmrobot.rigid.loader import load, load_urdf
from cmrobot.rigid.params import PARAMETERS, default_params, resolve_params
from cmrobot.rigid.payload import Payload
from cmrobot.rigid.robot import Pose, Robot
from cmrobot.rigid.spec import ClosureSpec
from cmrobot.rigid.workspace import Workspace, WorkspaceGrid

__all__ = [
    "CONFIGURATIONS",
    "ClosureSpec",
    "EndPoint",
    "PARAMETERS",
    "Payload",
    "Pose",
    "Robot",
    "Workspace",
    "WorkspaceGrid",
    "compile_urdf",
    "default_params",
    "forward_kinematics",
    "inverse_kinematics",
    "load",
    "load_urdf",
    "resolve_params",
]
