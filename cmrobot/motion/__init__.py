"""Motion: moves of the motor angles and the closed-loop motor torques along them.

* :mod:`~cmrobot.motion.closed_loop` -- q(theta), G = dq/dtheta and the exact drift term;
* :mod:`~cmrobot.motion.inverse_dynamics` -- motor torques tau = G^T rnea(...) with the payload;
* :mod:`~cmrobot.motion.trajectory` -- the sampled motion the planners return;
* :mod:`~cmrobot.motion.limits` -- the drives (speed, torque, rotor inertia, reducer) and ratings;
* :mod:`~cmrobot.motion.moves` -- time-optimal jerk-limited point-to-point moves (Ruckig);
* :mod:`~cmrobot.motion.cartesian` -- straight segments of A13 under speed/torque limits (toppra);
* :mod:`~cmrobot.motion.flexible` -- A13's elastic response to a move and its settling time;
* :mod:`~cmrobot.motion.pattern` -- pallet patterns (YAML, checked against the workspace);
* :mod:`~cmrobot.motion.cycle` -- pallet cycles: cycles per hour, settle waits, motor loads.

SI units; angles in rad (motor angles theta1..theta4 of the configuration).
"""

from cmrobot.motion.cartesian import cartesian_segment
from cmrobot.motion.closed_loop import LoopKinematics
from cmrobot.motion.cycle import CycleResult, pallet_cycle, pallet_cycles
from cmrobot.motion.flexible import FlexibleResponse, flexible_response
from cmrobot.motion.inverse_dynamics import MotorTorques, closed_loop_torques, static_torques
from cmrobot.motion.limits import DriveLimits, drive_limits, motor_loads, rating_summary
from cmrobot.motion.moves import point_to_point
from cmrobot.motion.pattern import PalletPattern, load_pattern
from cmrobot.motion.trajectory import Trajectory

__all__ = [
    "CycleResult",
    "DriveLimits",
    "FlexibleResponse",
    "LoopKinematics",
    "MotorTorques",
    "PalletPattern",
    "Trajectory",
    "cartesian_segment",
    "closed_loop_torques",
    "drive_limits",
    "flexible_response",
    "load_pattern",
    "motor_loads",
    "pallet_cycle",
    "pallet_cycles",
    "point_to_point",
    "rating_summary",
    "static_torques",
]
