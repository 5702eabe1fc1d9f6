"""Xacro model files of the CM robot and their default parameter file (data package)."""

from __future__ import annotations

from pathlib import Path

#: Folder holding ``cm_robot.urdf.xacro`` and ``macros.xacro``.
MODEL_DIR = Path(__file__).resolve().parent
#: The top-level Xacro file of configurations A-D.
XACRO_FILE = MODEL_DIR / "cm_robot.urdf.xacro"
#: The default parameter file (SI units, angles in deg).
DEFAULT_PARAMS_FILE = MODEL_DIR / "params" / "default.yaml"
