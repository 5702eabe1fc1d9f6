"""The batched inertia's defaults are the single-pose function's (its docstring says they agree)."""

from __future__ import annotations

import numpy as np

import cmrobot
from cmrobot.inertia.batch import inertia_batch
from cmrobot.inertia.composite import composite_inertia


def test_defaults_count_the_same_bodies_as_composite_inertia():
    robot = cmrobot.load("D")
    poses = np.radians([[0.0, 10.0, 40.0, 0.0], [20.0, 30.0, 60.0, 10.0]])
    batch = inertia_batch(robot, poses, host=True)
    for k, theta in enumerate(poses):
        single = composite_inertia(robot, theta_rad=theta, host=True)
        # the same bodies (the pedestal too): masses equal; tensors to the batch's closure
        # precision (it closes the poses as one sweep: ~1e-11 relative measured, 1e-9 allowed)
        np.testing.assert_allclose(batch.mass_kg, single.mass_kg, rtol=1e-12)
        np.testing.assert_allclose(batch.inertia_tensor_kgm2[k], single.inertia_tensor_kgm2, rtol=1e-9, atol=1e-9)
