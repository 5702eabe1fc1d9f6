"""A tour of the Python API: load D, close its loops, inertia, modes, residual vibration.

Run: ``python examples/quick_tour.py``. Tests import :func:`tour` and check its numbers.
"""

from __future__ import annotations

import numpy as np

import cmrobot
from cmrobot.dynamics.vibration import natural_frequencies, simulate_vibration
from cmrobot.inertia.composite import composite_inertia


def tour(config: str = "D", host_deg=(0.0, 10.0, 40.0, 0.0)) -> dict:
    """Numbers of configuration ``config`` at host angles ``host_deg`` [deg]."""
    robot = cmrobot.load(config)
    pose = robot.solve(np.radians(host_deg), host=True)  # closes every loop to 1e-10 m
    end = cmrobot.forward_kinematics(robot, pose.theta_rad)
    inertia = composite_inertia(robot, pose)  # about the world axes through the origin (eq. 6)
    modes = natural_frequencies(robot, pose, n_modes=6)
    response = simulate_vibration(robot, pose, t_end_s=1.0)  # -50 N, 10 ms at A13
    return {
        "motor_angles_deg": np.degrees(pose.theta_rad),
        "A13_m": end.position_m,
        "Jx_kgm2": inertia.Jx_kgm2,
        "Jz_kgm2": inertia.Jz_kgm2,
        "first_frequency_hz": modes.frequencies_hz[0],
        "max_z_mm": 1e3 * response.metrics["z"].max_amplitude_m,
    }


if __name__ == "__main__":
    for key, value in tour().items():
        print(f"{key:>20}: {np.round(value, 6)}")
