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
    │   ├── IdentifiabilityError  calibration targets that cannot determine the free parameters
    │   └── ShapingError  an input shaper that cannot be designed or applied as asked
    ├── MechanismError     a beam frame that is still a mechanism (also a cmrobot.fem.MechanismError)
    ├── AnalysisError      the FEM layer failed for another reason (e.g. an eigen-solver)
    ├── SweepError         a block of a sweep failed on every attempt (names the block)
    ├── SweepCancelled     a sweep was cancelled between two blocks (its finished blocks stay stored)
    ├── NoWorkersError     a Dask scheduler had no worker for too long (counts the blocks left)
    └── ViewerError        the Meshcat server could not be started or misbehaved

    MechanismWarning       a sweep met poses where a beam frame is a mechanism (they are
                           marked in the result and the sweep went on)

The FEM layer knows nothing of cmrobot and raises its own tree (:mod:`cmrobot.fem.errors`);
:func:`translate_fem_errors` is the one place where those become the errors above, with
their attributes kept.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TypeVar

from cmrobot.fem import errors as fem_errors

_F = TypeVar("_F", bound=Callable)


class CMRobotError(Exception):
    """Base class of every error raised by cmrobot."""

    def __reduce__(self):
        # errors travel back from worker processes (executors): rebuilt with their message
        # and attributes, whatever their __init__ takes
        return _rebuild_error, (type(self), self.args, self.__dict__)


def _rebuild_error(cls: type, args: tuple, state: dict) -> CMRobotError:
    error = cls.__new__(cls, *args)
    error.args = args
    error.__dict__.update(state)
    return error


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


class IdentifiabilityError(InputError):
    """The targets of a calibration cannot determine some of its free parameters.

    Attributes:
        parameters: Names of the undetermined parameters.
        identifiability: The :class:`cmrobot.dynamics.identifiability.Identifiability`
            analysis that found them.
    """

    def __init__(self, message: str, parameters=(), identifiability=None) -> None:
        super().__init__(message)
        self.parameters = tuple(parameters)
        self.identifiability = identifiability


class ShapingError(InputError):
    """An input shaper cannot be designed or applied as asked: a design frequency that is
    not a positive finite number, a damping ratio outside [0, 1), an EI tolerance outside
    (0, 1), a malformed impulse sequence or reference (:mod:`cmrobot.shaping`)."""


class MechanismError(CMRobotError, fem_errors.MechanismError):
    """A structural model has zero-stiffness modes (it is still a mechanism).

    Attributes (as :class:`cmrobot.fem.errors.MechanismError`): ``node``, ``dof``,
    ``hinge``, ``n_modes``.
    """


class MechanismWarning(UserWarning):
    """A sweep met poses where the beam model is a mechanism; they are marked, not fatal."""


class AnalysisError(CMRobotError):
    """The FEM layer failed for a reason other than bad input or a mechanism."""


class SweepError(CMRobotError):
    """A block of a sweep (a map, a fit's evaluations) failed on every attempt.

    Attributes:
        block_index: Position of the block in the sweep (from 0).
        block_label: What the block covers (e.g. its grid rows and angles).
        attempts: How many times the block was run.
    """

    def __init__(self, message: str, block_index: int, block_label: str, attempts: int) -> None:
        super().__init__(message)
        self.block_index = int(block_index)
        self.block_label = str(block_label)
        self.attempts = int(attempts)


class NoWorkersError(CMRobotError):
    """A Dask scheduler had no worker for too long while blocks of a sweep were left.

    Attributes:
        address: The scheduler's address.
        timeout_s: How long it had no worker [s].
        blocks_left: Blocks not finished when the sweep gave up.
        blocks_total: Blocks of the sweep (or of the batch that was running, inside
            :meth:`cmrobot.executors.Session.map`; :func:`cmrobot.sweep.run_sweep` re-counts
            over the whole sweep).
    """

    def __init__(self, message: str, address: str, timeout_s: float, blocks_left: int, blocks_total: int) -> None:
        super().__init__(message)
        self.address = str(address)
        self.timeout_s = float(timeout_s)
        self.blocks_left = int(blocks_left)
        self.blocks_total = int(blocks_total)


def no_workers_error(desc: str, address: str, timeout_s: float, blocks_left: int, blocks_total: int) -> NoWorkersError:
    """The :class:`NoWorkersError` of a sweep ``desc`` with its counts and what to do."""
    return NoWorkersError(f"{desc or 'sweep'}: the Dask scheduler at {address} has had no worker for {timeout_s:g} s with "
                          f"{blocks_left} of {blocks_total} blocks left; start workers with `dask worker {address}` and run again",
                          address=address, timeout_s=timeout_s, blocks_left=blocks_left, blocks_total=blocks_total)


class SweepCancelled(CMRobotError):
    """A sweep was cancelled between two of its blocks (:func:`cmrobot.sweep.run_sweep`); the
    blocks it finished stay in its block store, if it has one, for a resume.

    Attributes:
        blocks_done: Blocks finished (computed or resumed) before the cancellation.
        blocks_total: Blocks of the sweep.
    """

    def __init__(self, message: str, blocks_done: int, blocks_total: int) -> None:
        super().__init__(message)
        self.blocks_done = int(blocks_done)
        self.blocks_total = int(blocks_total)


class ViewerError(CMRobotError, RuntimeError):
    """The Meshcat server could not be started, or reported an unexpected address."""


def translate_fem_errors(function: _F) -> _F:
    """Decorator of the public functions that call the FEM layer: its errors leave them as
    cmrobot errors (``FEMInputError`` -> :class:`InputError`, ``MechanismError`` ->
    :class:`MechanismError` with node/DOF/hinge kept, other ``FEMError`` ->
    :class:`AnalysisError`), the original chained."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        try:
            return function(*args, **kwargs)
        except CMRobotError:
            raise
        except fem_errors.MechanismError as exc:
            raise MechanismError(str(exc), node=exc.node, dof=exc.dof, hinge=exc.hinge, n_modes=exc.n_modes) from exc
        except fem_errors.FEMInputError as exc:
            raise InputError(str(exc)) from exc
        except fem_errors.FEMError as exc:
            raise AnalysisError(str(exc)) from exc

    return wrapper  # type: ignore[return-value]
