"""Compile the Xacro model of a configuration into a URDF string."""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from importlib import resources
from pathlib import Path

import yaml

from cmrobot.errors import ModelError
from cmrobot.rigid.params import resolve_params

__all__ = ["CONFIGURATIONS", "compile_urdf", "compile_xacro_file"]

#: The model files (package data of ``cmrobot.urdf``).
MODEL_FILES = resources.files("cmrobot.urdf")
#: The top-level Xacro file of configurations A-D.
XACRO_NAME = "cm_robot.urdf.xacro"

#: The four configurations, host first; each contains the previous one.
CONFIGURATIONS: tuple[str, ...] = ("A", "B", "C", "D")


def check_config(config: str) -> str:
    """Return the configuration name upper-cased, or raise ModelError listing the valid ones."""
    name = str(config).strip().upper()
    if name not in CONFIGURATIONS:
        raise ModelError(f"unknown configuration {config!r}; choose one of {', '.join(CONFIGURATIONS)}")
    return name


def compile_xacro_file(path, subargs: Mapping[str, str] | None = None) -> str:
    """Compile any Xacro file to a URDF string (no ROS needed).

    Raises:
        ModelError: the file is missing or malformed; the xacro message is included.
    """
    from xacrodoc import XacroDoc

    path = Path(path)
    if not path.is_file():
        raise ModelError(f"Xacro file {str(path)!r} does not exist")
    try:
        return XacroDoc.from_file(str(path), subargs=dict(subargs or {})).to_urdf_string()
    except Exception as exc:  # xacro raises many unrelated types
        raise ModelError(f"cannot compile Xacro file {str(path)!r}: {type(exc).__name__}: {exc}") from exc


def compile_urdf(config: str = "A", params: Mapping[str, float] | None = None) -> str:
    """URDF text of configuration ``config`` with parameters ``params``.

    Args:
        config: ``"A"``, ``"B"``, ``"C"`` or ``"D"``.
        params: Overrides of the default parameters (SI units, angles in deg); see
            :data:`cmrobot.rigid.params.PARAMETERS`.

    Returns:
        The URDF, with the loop cuts, couplings, actuation and host map declared in its
        ``<cmrobot>`` element.
    """
    config = check_config(config)
    resolved = resolve_params(params)
    with tempfile.TemporaryDirectory(prefix="cmrobot-") as tmp, resources.as_file(MODEL_FILES / XACRO_NAME) as xacro:
        params_file = Path(tmp) / "params.yaml"
        params_file.write_text(yaml.safe_dump(resolved), encoding="utf-8")
        return compile_xacro_file(xacro, {"config": config, "params": str(params_file)})
