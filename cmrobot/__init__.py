"""cmrobot: rigid-flexible analysis of controllable-mechanism (CM) palletizing robots.

Subpackages, in the order they depend on each other (each imports only those before it):

* :mod:`cmrobot.fem` -- a 3-D Timoshenko beam FEM that knows nothing of robots;
* :mod:`cmrobot.errors`, :mod:`cmrobot.io` -- the error tree and atomic file output;
* :mod:`cmrobot.rigid` -- Xacro models of configurations A-D in Pinocchio, loops closed;
* :mod:`cmrobot.inertia` -- composite inertia and its workspace maps;
* :mod:`cmrobot.bridge` -- the beam frame of a robot at a pose;
* :mod:`cmrobot.dynamics` -- modes, residual vibration, fitting;
* :mod:`cmrobot.motion` -- moves (Ruckig), closed-loop motor torques with the payload;
* :mod:`cmrobot.viz` -- Meshcat views, schematics and figures;
* :mod:`cmrobot.cli` -- the command line;
* :mod:`cmrobot.service` -- the JSON HTTP API and the interactive page (``cmrobot serve``;
  the ``service`` extra).

The names below are imported on first use, so ``import cmrobot.fem`` needs numpy and
scipy only. SI units; angles in rad in the API.
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("cmrobot")
except PackageNotFoundError:  # pragma: no cover - running from a tree that was never installed
    __version__ = "0+unknown"

#: Public name -> module that defines it.
_LAZY = {
    "CONFIGURATIONS": "cmrobot.rigid",
    "ClosureSpec": "cmrobot.rigid",
    "PARAMETERS": "cmrobot.rigid",
    "Payload": "cmrobot.rigid",
    "Pose": "cmrobot.rigid",
    "Robot": "cmrobot.rigid",
    "Workspace": "cmrobot.rigid",
    "WorkspaceGrid": "cmrobot.rigid",
    "compile_urdf": "cmrobot.rigid",
    "default_params": "cmrobot.rigid",
    "forward_kinematics": "cmrobot.rigid",
    "inverse_kinematics": "cmrobot.rigid",
    "load": "cmrobot.rigid",
    "load_urdf": "cmrobot.rigid",
    "resolve_params": "cmrobot.rigid",
    "CMRobotError": "cmrobot.errors",
    "ClosureError": "cmrobot.errors",
    "IdentifiabilityError": "cmrobot.errors",
    "InputError": "cmrobot.errors",
    "KinematicsError": "cmrobot.errors",
    "MechanismError": "cmrobot.errors",
    "ModelError": "cmrobot.errors",
    "NoWorkersError": "cmrobot.errors",
    "ParameterError": "cmrobot.errors",
    "SweepCancelled": "cmrobot.errors",
    "SweepError": "cmrobot.errors",
    "ViewerError": "cmrobot.errors",
    "WorkspaceError": "cmrobot.errors",
    "Executor": "cmrobot.executors",
}

__all__ = ["__version__", *sorted(_LAZY)]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'cmrobot' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
