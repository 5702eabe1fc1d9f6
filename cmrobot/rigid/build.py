"""The URDF text of a configuration for a parameter set (no Xacro run per parameter set)."""

from __future__ import annotations

from collections.abc import Mapping

from cmrobot.errors import ModelError
from cmrobot.rigid.params import resolve_params
from cmrobot.rigid.template import model_template

__all__ = ["CONFIGURATIONS", "check_config", "compile_urdf"]

#: The four configurations, host first; each contains the previous one.
CONFIGURATIONS: tuple[str, ...] = ("A", "B", "C", "D")


def check_config(config: str) -> str:
    """Return the configuration name upper-cased, or raise ModelError listing the valid ones."""
    name = str(config).strip().upper()
    if name not in CONFIGURATIONS:
        raise ModelError(f"unknown configuration {config!r}; choose one of {', '.join(CONFIGURATIONS)}")
    return name


def compile_urdf(config: str = "A", params: Mapping[str, float] | None = None) -> str:
    """URDF text of configuration ``config`` with parameters ``params``.

    The Xacro model runs once per configuration and process, with symbolic parameters
    (:mod:`cmrobot.rigid.template`); the text for ``params`` is that output with the
    replayed numbers -- the same text Xacro prints for them.

    Args:
        config: ``"A"``, ``"B"``, ``"C"`` or ``"D"``.
        params: Overrides of the default parameters (SI units, angles in deg); see
            :data:`cmrobot.rigid.params.PARAMETERS`.

    Returns:
        The URDF, with the loop cuts, couplings, actuation and host map declared in its
        ``<cmrobot>`` element.
    """
    template = model_template(check_config(config))
    return template.urdf(template.outputs(resolve_params(params)))
