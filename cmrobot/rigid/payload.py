"""The carried box: a rigid body fixed to the gripper at A13.

A :class:`Payload` is plain data (mass, size or inertia tensor, centre-of-mass offset);
:func:`attach_payload` returns a copy of a robot's Pinocchio model with the box added as a
frame of the gripper body carrying its inertia (``model.addFrame(..., append_inertia)``:
the body's inertia grows by the box's, so composite inertia, gravity and inverse dynamics
all include it). The beam model (:mod:`cmrobot.bridge.beam_model`) finds the box there and
lumps it, with its offset, on the node of A13.

Frames: the offset and the inertia tensor are expressed in the gripper's frame (origin at
A13, z up along the gripper's yaw axis, turning with theta4). The gripper plate hangs below
A13; its underside is ``1.5 * gripper_h_m`` below A13, and a box without an explicit offset
hangs centred under it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from cmrobot.errors import InputError, ModelError

__all__ = [
    "MAX_PAYLOAD_KG",
    "MAX_PAYLOAD_SIZE_M",
    "PAYLOAD_FRAME",
    "Payload",
    "attach_payload",
    "check_rated",
    "payload_inertia",
    "plate_underside_m",
]

#: Name of the frame that carries the box in the Pinocchio model (and of its lumped body
#: in the beam model).
PAYLOAD_FRAME = "payload"
#: Frame of the body the box is fixed to.
GRIPPER_FRAME = "gripper"
#: Largest mass accepted [kg]: beyond it the number is a typo, not a box (the rated payload
#: check, :func:`check_rated`, is the engineering limit).
MAX_PAYLOAD_KG = 1000.0
#: Largest box side and centre-of-mass offset accepted [m].
MAX_PAYLOAD_SIZE_M = 5.0


def _vector(value, name: str, *, positive: bool) -> tuple[float, float, float]:
    try:
        v = tuple(float(x) for x in np.asarray(value, dtype=float).reshape(-1))
    except (TypeError, ValueError) as exc:
        raise InputError(f"payload {name} = {value!r} must be three numbers in m") from exc
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise InputError(f"payload {name} = {value!r} must be three finite numbers in m (x, y, z in the gripper frame)")
    low = 0.0 if positive else -MAX_PAYLOAD_SIZE_M
    if any((x <= 0.0 if positive else x < low) or x > MAX_PAYLOAD_SIZE_M for x in v):
        allowed = f"(0, {MAX_PAYLOAD_SIZE_M:g}] m each" if positive else f"[{-MAX_PAYLOAD_SIZE_M:g}, {MAX_PAYLOAD_SIZE_M:g}] m each"
        raise InputError(f"payload {name} = {list(v)} m is outside {allowed}")
    return v


@dataclass(frozen=True)
class Payload:
    """A box carried by the gripper.

    Give its size (a uniform solid box) or its inertia tensor about its centre of mass, not
    both; neither is a point mass.

    Attributes:
        mass_kg: Mass [kg], in (0, 1000].
        box_m: Box sides (lx, ly, lz) [m] along the gripper frame's x, y, z, each in (0, 5].
        inertia_kgm2: Inertia tensor about the centre of mass, gripper-frame axes [kg m^2]
            (3 x 3 nested tuples; symmetric, positive semi-definite, triangle inequalities).
        offset_m: Centre of mass from A13 in the gripper frame [m], each in [-5, 5]; None:
            centred under the gripper plate, ``(0, 0, -(1.5 gripper_h_m + lz / 2))``.
        name: Label in reports.

    Raises:
        InputError: a value that is not finite or out of its range (the message names it).
    """

    mass_kg: float
    box_m: tuple[float, float, float] | None = None
    inertia_kgm2: tuple | None = None
    offset_m: tuple[float, float, float] | None = None
    name: str = "box"

    def __post_init__(self) -> None:
        try:
            mass = float(self.mass_kg)
        except (TypeError, ValueError) as exc:
            raise InputError(f"payload mass_kg = {self.mass_kg!r} must be a number in (0, {MAX_PAYLOAD_KG:g}] kg") from exc
        if not (math.isfinite(mass) and 0.0 < mass <= MAX_PAYLOAD_KG):
            raise InputError(f"payload mass_kg = {self.mass_kg!r} must be in (0, {MAX_PAYLOAD_KG:g}] kg "
                             "(no payload: pass payload=None)")
        object.__setattr__(self, "mass_kg", mass)
        if self.box_m is not None and self.inertia_kgm2 is not None:
            raise InputError("payload: give its box size box_m or its inertia tensor inertia_kgm2, not both")
        if self.box_m is not None:
            object.__setattr__(self, "box_m", _vector(self.box_m, "box_m", positive=True))
        if self.inertia_kgm2 is not None:
            object.__setattr__(self, "inertia_kgm2", _check_tensor(self.inertia_kgm2))
        if self.offset_m is not None:
            object.__setattr__(self, "offset_m", _vector(self.offset_m, "offset_m", positive=False))

    def inertia_com_kgm2(self) -> np.ndarray:
        """3 x 3 inertia tensor about the centre of mass, gripper-frame axes [kg m^2]."""
        if self.inertia_kgm2 is not None:
            return np.array(self.inertia_kgm2, dtype=float)
        if self.box_m is None:
            return np.zeros((3, 3))
        lx, ly, lz = self.box_m
        return self.mass_kg / 12.0 * np.diag([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])

    def com_offset_m(self, params: Mapping[str, float] | None = None) -> np.ndarray:
        """Centre of mass from A13 in the gripper frame [m] (the default needs ``gripper_h_m``)."""
        if self.offset_m is not None:
            return np.array(self.offset_m, dtype=float)
        lz = self.box_m[2] if self.box_m is not None else 0.0
        return np.array([0.0, 0.0, -(plate_underside_m(params) + 0.5 * lz)])

    def to_dict(self, params: Mapping[str, float] | None = None) -> dict:
        """JSON-ready description (SI units)."""
        return {"name": self.name, "mass_kg": self.mass_kg, "box_m": None if self.box_m is None else list(self.box_m),
                "inertia_com_kgm2": self.inertia_com_kgm2().tolist(), "offset_m": self.com_offset_m(params).tolist(),
                "frame": "gripper (origin A13, z up, turns with theta4)"}


def _check_tensor(value) -> tuple:
    try:
        tensor = np.array(value, dtype=float).reshape(3, 3)
    except (TypeError, ValueError) as exc:
        raise InputError(f"payload inertia_kgm2 = {value!r} must be a 3 x 3 tensor in kg m^2") from exc
    scale = max(1e-12, float(np.abs(tensor).max()))
    if not np.isfinite(tensor).all() or not np.allclose(tensor, tensor.T, atol=1e-9 * scale):
        raise InputError(f"payload inertia_kgm2 = {tensor.tolist()} kg m^2 must be finite and symmetric")
    eig = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
    tol = 1e-9 * scale
    if eig.min() < -tol or any(eig[i] + eig[j] < eig[k] - tol for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1))):
        raise InputError(f"payload inertia_kgm2 has principal moments {eig.tolist()} kg m^2: they must be >= 0 and "
                         "satisfy the triangle inequality (each <= the sum of the other two) to be a rigid body's")
    return tuple(tuple(float(x) for x in row) for row in 0.5 * (tensor + tensor.T))


def plate_underside_m(params: Mapping[str, float] | None) -> float:
    """Depth of the gripper plate's underside below A13 [m]: ``1.5 * gripper_h_m`` (the plate,
    ``gripper_h_m`` thick, is centred ``gripper_h_m`` below A13)."""
    if not params or "gripper_h_m" not in params:
        raise InputError("payload without offset_m: its default (centred under the gripper plate) needs the parameter "
                         "gripper_h_m; give offset_m explicitly for a robot without it")
    return 1.5 * float(params["gripper_h_m"])


def payload_inertia(payload: Payload, params: Mapping[str, float] | None = None) -> pin.Inertia:
    """The box's spatial inertia in the gripper frame (Pinocchio ``Inertia``)."""
    return pin.Inertia(payload.mass_kg, payload.com_offset_m(params), payload.inertia_com_kgm2())


def check_rated(payload: Payload | None, params: Mapping[str, float], *, allow_overload: bool = False) -> None:
    """InputError when the payload is heavier than ``rated_payload_kg`` (unless ``allow_overload``)."""
    if payload is None or allow_overload or "rated_payload_kg" not in params:
        return
    rated = float(params["rated_payload_kg"])
    if payload.mass_kg > rated:
        raise InputError(f"payload {payload.name!r} of {payload.mass_kg:g} kg exceeds the rated payload "
                         f"rated_payload_kg = {rated:g} kg (allowed (0, {rated:g}] kg); lighten it, raise "
                         "rated_payload_kg, or pass allow_overload=True (--allow-overload)")


def attach_payload(model: pin.Model, payload: Payload, params: Mapping[str, float] | None = None) -> pin.Model:
    """A copy of ``model`` with the box fixed to the gripper body.

    The box is a frame :data:`PAYLOAD_FRAME` (type ``FIXED_JOINT``, placed at its centre of
    mass, carrying its inertia) appended to the gripper frame's joint, whose body inertia
    grows by the box's.

    Raises:
        ModelError: the model has no ``gripper`` frame, or already carries a payload.
    """
    if not model.existFrame(GRIPPER_FRAME):
        raise ModelError(f"the model has no {GRIPPER_FRAME!r} frame to fix the payload to")
    if model.existFrame(PAYLOAD_FRAME):
        raise ModelError(f"the model already carries a payload (frame {PAYLOAD_FRAME!r}); attach it to the empty model")
    out = pin.Model(model)
    parent = out.getFrameId(GRIPPER_FRAME)
    gripper = out.frames[parent]
    com = payload.com_offset_m(params)
    placement = gripper.placement * pin.SE3(np.eye(3), com)
    inertia = pin.Inertia(payload.mass_kg, np.zeros(3), payload.inertia_com_kgm2())
    frame = pin.Frame(PAYLOAD_FRAME, gripper.parentJoint, parent, placement, pin.FrameType.FIXED_JOINT, inertia)
    out.addFrame(frame, True)
    return out
