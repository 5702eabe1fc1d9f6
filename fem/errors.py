"""Exceptions raised by the :mod:`fem` package.

Every exception message names the offending value, states what is allowed
and suggests a fix, so that a failing model can be repaired without reading
the source.

Hierarchy::

    FEMError (Exception)
    ├── FEMInputError (FEMError, ValueError)   bad user input
    └── MechanismError (FEMError)              structure still a mechanism
"""

from __future__ import annotations

__all__ = ["FEMError", "FEMInputError", "MechanismError"]


class FEMError(Exception):
    """Base class of every error raised by :mod:`fem`."""


class FEMInputError(FEMError, ValueError):
    """Invalid input (non-physical value, inconsistent model, bad option)."""


class MechanismError(FEMError):
    """The assembled structure still has zero-stiffness (mechanism) modes.

    Attributes:
        node: Index of the node with the largest motion in the first
            mechanism mode (``None`` if a hinge is reported instead).
        dof: Name of that node's DOF (``"ux"`` ... ``"rz"``) or ``None``.
        hinge: Index of a free hinge that takes part in a mechanism mode, or
            ``None``.
        n_modes: Number of zero-stiffness modes found.
    """

    def __init__(
        self,
        message: str,
        *,
        node: int | None = None,
        dof: str | None = None,
        hinge: int | None = None,
        n_modes: int = 0,
    ) -> None:
        super().__init__(message)
        self.node = node
        self.dof = dof
        self.hinge = hinge
        self.n_modes = n_modes
