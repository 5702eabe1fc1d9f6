"""Natural frequencies at many poses in one call (the batch service endpoint's computation).

Every pose is the single pose's computation: closed from the solver's cold start
(:meth:`cmrobot.Robot.solve`) and analysed by
:func:`cmrobot.dynamics.vibration.natural_frequencies` (the beam model built once per
robot and options, turned to the pose), so each answer equals the single-pose one to the
last bit. The poses run in blocks of :data:`BLOCK_POSES` on the sweep engine
(:func:`cmrobot.sweep.run_sweep`, serially on the calling thread): between two blocks it
reports the fraction done and asks ``cancelled()``, so a caller with a deadline stops the
work within one block (a few tenths of a second). A pose outside the workspace, whose
loops do not close or where the beam model is a mechanism is reported in ``errors`` by its
index, NaN in the arrays; the others are answered.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cmrobot.dynamics.vibration import natural_frequencies
from cmrobot.errors import ClosureError, InputError, MechanismError, WorkspaceError
from cmrobot.executors import Executor
from cmrobot.inertia.batch import batch_angles
from cmrobot.rigid.robot import Robot
from cmrobot.sweep import run_sweep

__all__ = ["BLOCK_POSES", "MAX_POSES", "ModesBatch", "modes_batch"]

#: Most poses of one call (10-20 ms each on one core: a few minutes at most).
MAX_POSES = 10_000
#: Poses per block of the sweep (progress and cancellation are looked at between blocks).
BLOCK_POSES = 8
#: Most modes asked at each pose (the service's single-pose limit).
MAX_MODES = 50
#: What makes one pose unanswerable (the others are answered).
POSE_ERRORS = (WorkspaceError, ClosureError, MechanismError)


@dataclass(frozen=True)
class ModesBatch:
    """Natural frequencies of the beam model at a batch of poses (NaN at the poses named in ``errors``).

    Attributes:
        config: Configuration name.
        theta_rad: Motor angles of each pose [rad], (k, 4).
        host_theta_rad: The same poses as host (configuration A) angles [rad], (k, 4).
        frequencies_hz: The lowest ``n_modes`` natural frequencies of each pose, ascending [Hz], (k, n_modes).
        first_in_plane_hz: Lowest frequency moving A13 in the arm plane [Hz], (k,) (NaN: none, or an error).
        first_lateral_hz: Lowest frequency moving A13 across the arm plane [Hz], (k,) (NaN: none, or an error).
        n_elements: Beam elements of the model (the same at every pose; 0: no pose answered).
        closure_residual_m: Largest loop-closure gap of the poses answered [m].
        errors: ``((index, message), ...)`` of the poses not answered.
        n_modes: Modes asked at each pose.
        locked: Actuated joints rigid (else the reducer stiffness of the parameters).
        params: The robot's parameters (SI, deg) the models were built from.
    """

    config: str
    theta_rad: np.ndarray
    host_theta_rad: np.ndarray
    frequencies_hz: np.ndarray
    first_in_plane_hz: np.ndarray
    first_lateral_hz: np.ndarray
    n_elements: int
    closure_residual_m: float
    errors: tuple
    n_modes: int
    locked: bool
    params: dict


def _block_modes(robot: Robot, host: bool, n_modes: int, locked: bool, thetas: np.ndarray) -> list:
    """One block of the sweep: per pose (the angles as asked [rad]) ``(frequencies [Hz], first in-plane [Hz],
    first lateral [Hz], closure gap [m], elements)``, or the message of why it has none."""
    out = []
    for theta in thetas:
        try:
            pose = robot.solve(theta, host=host)  # the single pose's call, on the angles as asked
            modes = natural_frequencies(robot, pose, n_modes=n_modes, locked=locked)
        except POSE_ERRORS as exc:
            out.append(str(exc))
            continue
        out.append((modes.frequencies_hz, modes.first_in_plane_hz(), modes.first_lateral_hz(), pose.residual_m, modes.n_elements))
    return out


def modes_batch(robot: Robot, theta_rad, *, host: bool = False, n_modes: int = 10, locked: bool = False,
                cancelled: Callable[[], bool] | None = None, on_progress: Callable[[float], None] | None = None,
                progress: bool | None = None) -> ModesBatch:
    """Lowest ``n_modes`` natural frequencies of ``robot`` at every pose of ``theta_rad`` (module docstring).

    Args:
        robot: A CM robot configuration (with its beam model).
        theta_rad: Poses, (k, 4) motor angles [rad] (host angles with ``host=True``), 1..:data:`MAX_POSES`.
        host: The angles are host (configuration A) angles.
        n_modes: Modes per pose, 1..:data:`MAX_MODES`.
        locked: Actuated joints rigid; default: the reducer stiffness ``reducer_stiffness_nm_per_rad``.
        cancelled: Asked between blocks; True stops the batch (:class:`~cmrobot.errors.SweepCancelled`).
        on_progress: Called with the fraction of poses done (0-1] after each block.
        progress: Show a progress bar of the blocks (None: only on a terminal).

    Raises:
        InputError: a batch of the wrong shape or size, non-finite angles or a bad ``n_modes``.
        SweepCancelled: ``cancelled()`` was true between two blocks.
    """
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or not 1 <= n_modes <= MAX_MODES:
        raise InputError(f"n_modes = {n_modes!r} must be an integer in 1..{MAX_MODES}")
    theta, host_theta = batch_angles(robot, theta_rad, host=host, max_poses=MAX_POSES)
    asked = host_theta if host else theta
    k, n_modes = len(theta), int(n_modes)
    frequencies, in_plane, lateral = np.full((k, n_modes), np.nan), np.full(k, np.nan), np.full(k, np.nan)
    errors, worst, elements = [], 0.0, 0
    starts = range(0, k, BLOCK_POSES)
    poses_done = None if on_progress is None else (  # the engine counts blocks, the caller poses
        lambda fraction: on_progress(min(k, round(fraction * len(starts)) * BLOCK_POSES) / k))
    function = functools.partial(_block_modes, robot, bool(host), n_modes, bool(locked))
    # retries=0: every error a pose can give is caught in the block; anything else would fail again
    results = run_sweep(function, [asked[s : s + BLOCK_POSES] for s in starts], executor=Executor(retries=0),
                        desc=f"modes of {k} poses of {robot.config}", progress=progress, on_progress=poses_done,
                        cancelled=cancelled)
    for index, answers in results:
        for i, answer in enumerate(answers, start=starts[index]):
            if isinstance(answer, str):
                errors.append((i, answer))
                continue
            frequencies[i], in_plane[i], lateral[i], residual_m, elements = answer
            worst = max(worst, residual_m)
    return ModesBatch(robot.config, theta, host_theta, frequencies, in_plane, lateral, int(elements), worst, tuple(errors),
                      n_modes, bool(locked), dict(robot.params))
