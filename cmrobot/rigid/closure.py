"""Closed-loop kinematics: Gauss-Newton on the world-frame gaps of the loop cuts.

Given the actuated joint angles, the passive joints are found so that every declared
closure holds: the two frames of a ``point`` cut coincide (gap in the world frame, from
``oMf`` after ``framesForwardKinematics``; Jacobian from ``getFrameJacobian`` in
``LOCAL_WORLD_ALIGNED`` restricted to the passive columns), and every ``joint_coupling``
row is satisfied. Nothing assumes ideal parallelograms.

Continuation: a solve starts from a :class:`ClosureState` (a closed configuration, its
motor angles and the linearisation there): a tangent predictor
``q_p = q_p,start + S (theta - theta_start)`` with ``S = -J_p^+ J_a`` kept from that
Jacobian (exact for ideal parallelograms, where the passive angles are linear in the
motor angles), then chord/Newton steps, refreshing the Jacobian when the contraction is
poor, and subdividing the step from the start if Newton fails.

A solve is a function of its arguments only: the solver keeps no state between calls
(the start is the closed neutral configuration, the same for every call, unless the
caller passes one -- a sweep passes the state of its previous pose, ``guess=result``),
and its Pinocchio data and scratch arrays are per thread, so one solver may serve many
threads at once.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from cmrobot.errors import ClosureError, InputError, ModelError
from cmrobot.rigid.spec import ClosureSpec

__all__ = ["ClosureResult", "ClosureSolver", "ClosureState", "PlacedSweep", "close_sequence", "close_sequence_placed"]


class ClosureState(NamedTuple):
    """Where a continuation starts: a closed configuration and the linearisation there
    (immutable -- a named tuple, cheap to make once per pose of a sweep -- and never changed
    in place by the solver, so a state may be shared between threads).

    Attributes:
        q: The closed configuration [rad].
        theta_rad: Its actuated angles [rad].
        pinv: Pseudo-inverse of the passive closure Jacobian the last correction used (or None).
        tangent: Passive tangent ``S = -J_p^+ J_a`` [rad/rad] (or None).
        full_tangent: ``dq/dtheta`` over all coordinates (nq, n) from ``tangent`` [rad/rad],
            None when the configuration space is not a vector space (``nq != nv``).
    """

    q: np.ndarray
    theta_rad: np.ndarray
    pinv: np.ndarray | None
    tangent: np.ndarray | None
    full_tangent: np.ndarray | None

    def __repr__(self) -> str:
        return f"ClosureState(theta_rad={self.theta_rad.tolist()}, nq={self.q.size})"


@dataclass(frozen=True)
class ClosureResult:
    """One closed pose.

    Attributes:
        q: Full configuration vector [rad for revolute joints].
        residual_m: Largest closure gap left [m] (couplings in [rad]).
        iterations: Newton/chord corrections used.
        state: The continuation state at this pose: pass it (or this result) as the
            ``guess`` of the next solve of a sweep to continue from here.
    """

    q: np.ndarray
    residual_m: float
    iterations: int
    state: ClosureState = field(repr=False, compare=False)


def _all_finite(values: np.ndarray) -> bool:
    """Every entry finite (``np.isfinite(values).all()`` without the Python-level ``all``
    wrapper: it runs on every pose of a sweep)."""
    return bool(_LOGICAL_AND(np.isfinite(values)))


_LOGICAL_AND = np.logical_and.reduce


class _NotClosable:
    """Marker: the neutral configuration cannot be closed at its own motor angles."""


class ClosureSolver:
    """Solves the loops of one Pinocchio model.

    Args:
        model: The tree model (``pin.Model``).
        closures: Loop cuts and couplings.
        actuated_joints: Names of the joints whose angles are given.
        tol_m: Convergence tolerance on the largest gap [m] (and coupling [rad]).
        max_iter: Newton/chord corrections per attempt.
    """

    def __init__(
        self,
        model: pin.Model,
        closures: Sequence[ClosureSpec],
        actuated_joints: Sequence[str],
        tol_m: float = 1e-10,
        max_iter: int = 25,
    ) -> None:
        self.model = model
        self.closures = tuple(closures)
        if not (isinstance(tol_m, (int, float, np.floating)) and 0.0 < float(tol_m) <= 1e-3):
            raise InputError(f"closure tolerance tol_m = {tol_m!r} m must be a number in (0, 1e-3] m (default 1e-10)")
        if not (isinstance(max_iter, (int, np.integer)) and 1 <= max_iter <= 1000):
            raise InputError(f"max_iter = {max_iter!r} must be an integer in [1, 1000]")
        self.tol_m = float(tol_m)
        self.max_iter = int(max_iter)
        self._direct = model.nq == model.nv
        self._nq = model.nq
        self.act_q = np.array([self._joint(name).idx_q for name in actuated_joints], dtype=int)
        self.act_v = np.array([self._joint(name).idx_v for name in actuated_joints], dtype=int)
        self._n_act = len(self.act_q)
        for name in actuated_joints:
            if self._joint(name).nv != 1:
                raise ModelError(f"actuated joint {name!r} must have one DOF, it has {self._joint(name).nv}")
        self._pairs = []
        self._couplings = []
        for closure in self.closures:
            if closure.type == "point":
                self._pairs.append((self._frame(closure.frame1), self._frame(closure.frame2)))
            else:
                idx = np.array([self._joint(j).idx_q for j in (t[0] for t in closure.terms)], dtype=int)
                coef = np.array([t[1] for t in closure.terms])
                self._couplings.append((idx, coef, closure.offset_rad))
        self._frame_ids = [f for pair in self._pairs for f in pair]
        self.constraint_models = [self._anchor(c, f1, f2) for c, (f1, f2) in zip((c for c in self.closures if c.type == "point"), self._pairs)]
        self._local = threading.local()  # per thread: Pinocchio data, constraint data, scratch
        self.n_rows = 3 * len(self._pairs) + len(self._couplings)
        self.passive_v = self._find_passive()
        self._cold: ClosureState | _NotClosable | None = None  # the closed neutral pose (a pure function of the model)
        self._batch = None

    @property
    def data(self) -> pin.Data:
        """This thread's Pinocchio data (``pin.Data`` is not thread-safe: each thread has its own)."""
        return self._scratch()[0]

    def _scratch(self) -> tuple:
        """This thread's ``(data, frame points (k, 3), [(constraint model, its data)])``."""
        scratch = getattr(self._local, "scratch", None)
        if scratch is None:
            scratch = self._local.scratch = (self.model.createData(), np.zeros((len(self._frame_ids), 3)),
                                             [(cm, cm.createData()) for cm in self.constraint_models])
        return scratch

    # -- set-up --------------------------------------------------------------------------
    def _joint(self, name: str):
        if not self.model.existJointName(name):
            names = [self.model.names[i] for i in range(1, self.model.njoints)]
            raise ModelError(f"joint {name!r} is not in the model; joints are: {', '.join(names)}")
        return self.model.joints[self.model.getJointId(name)]

    def _frame(self, name: str) -> int:
        if not self.model.existFrame(name):
            names = sorted({f.name for f in self.model.frames})
            raise ModelError(f"closure frame {name!r} is not in the model; frames are: {', '.join(names)}")
        return self.model.getFrameId(name)

    def _anchor(self, closure: ClosureSpec, f1: int, f2: int):
        """Pinocchio PointAnchorConstraintModel of a point cut."""
        a, b = self.model.frames[f1], self.model.frames[f2]
        cm = pin.PointAnchorConstraintModel(self.model, a.parentJoint, a.placement, b.parentJoint, b.placement)
        cm.name = closure.name
        return cm

    def _find_passive(self) -> np.ndarray:
        """Non-actuated DOF that move some closure (the others keep their given value)."""
        if self.n_rows == 0:
            return np.zeros(0, dtype=int)
        jac = self.jacobian(pin.neutral(self.model))
        others = np.setdiff1d(np.arange(self.model.nv), self.act_v)
        return others[np.abs(jac[:, others]).max(axis=0) > 0]

    # -- residual and Jacobian ---------------------------------------------------------
    def residual(self, q: np.ndarray, *, kinematics_done: bool = False) -> np.ndarray:
        """Closure gaps at ``q``: 3 world-frame components [m] per point cut, then couplings [rad].

        Args:
            q: Configuration.
            kinematics_done: ``data.oMi`` already holds the placements of ``q`` (e.g. after
                ``crba`` with ``Convention.WORLD``); skip the forward kinematics.
        """
        model, (data, points, _) = self.model, self._scratch()
        if not kinematics_done:
            pin.forwardKinematics(model, data, q)
        update = pin.updateFramePlacement
        for k, f in enumerate(self._frame_ids):
            points[k] = update(model, data, f).translation
        r = (points[0::2] - points[1::2]).ravel()
        if self._couplings:
            r = np.concatenate([r, [coef @ q[idx] - offset for idx, coef, offset in self._couplings]])
        return r

    def gap(self, q: np.ndarray, *, kinematics_done: bool = False) -> float:
        """Largest closure gap at ``q``: Euclidean norm of each cut [m] from Pinocchio's
        ``PointAnchorConstraintModel.calc`` (and |coupling| [rad]).

        Args:
            kinematics_done: ``data.oMi`` already holds the placements of ``q``.
        """
        model, (data, _, anchors) = self.model, self._scratch()
        if not kinematics_done:
            pin.forwardKinematics(model, data, q)
        worst = 0.0
        for cm, cd in anchors:
            cm.calc(model, data, cd)
            e = cd.constraint_position_error
            worst = max(worst, float(e @ e))
        worst = worst**0.5
        for idx, coef, offset in self._couplings:
            worst = max(worst, abs(coef @ q[idx] - offset))
        # max() drops a NaN that comes second: a configuration that is not finite is never closed
        return float(worst) if _all_finite(q) and math.isfinite(worst) else float("inf")

    def _max_gap(self, r: np.ndarray) -> float:
        """Largest gap of a residual vector: per-cut Euclidean norm [m], couplings |.| [rad]."""
        n = 3 * len(self._pairs)
        worst = float(np.sqrt((r[:n].reshape(-1, 3) ** 2).sum(axis=1)).max()) if n else 0.0
        return max(worst, float(np.abs(r[n:]).max())) if r.size > n else worst

    def predict(self, theta: np.ndarray, state: ClosureState | None) -> np.ndarray | None:
        """Tangent-predictor configuration for ``theta`` [rad] from ``state`` (None if no
        state or no vector-space predictor)."""
        if state is None or state.full_tangent is None:
            return None
        return state.q + state.full_tangent @ (theta - state.theta_rad)

    def predict_many(self, thetas: np.ndarray, state: ClosureState | None) -> np.ndarray | None:
        """Tangent-predictor configurations (k, nq) for motor angles ``thetas`` (k, n) [rad] from ``state``."""
        if state is None or state.full_tangent is None:
            return None
        return state.q + (thetas - state.theta_rad) @ state.full_tangent.T

    def gaps(self, qs: np.ndarray) -> np.ndarray | None:
        """Largest closure gap [m] of each configuration in ``qs`` (k, nq), vectorised
        (:class:`~cmrobot.rigid.batch.BatchFramePositions`); None if the model is not all-revolute."""
        kinematics = self._kinematics()
        if kinematics is None:
            return None
        return self._gaps_of(qs, kinematics.positions(qs) if self._frame_ids else None)

    def placed_gaps(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(gaps [m] (k,), rotation (njoints, k, 3, 3), origin (njoints, k, 3) [m])``: :meth:`gaps`
        and the world placement of every joint's body at ``qs`` (joint-major), from one pass of the
        batched kinematics (the placements the gaps were measured with); None if the model is not
        all-revolute."""
        kinematics = self._kinematics()
        if kinematics is None:
            return None
        points, rotation, origin = kinematics.placed_positions(qs)
        return self._gaps_of(qs, points if self._frame_ids else None), rotation, origin

    def placements(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """World rotation (njoints, k, 3, 3) and origin (njoints, k, 3) [m] of every joint's body at
        ``qs`` (:meth:`~cmrobot.rigid.batch.BatchFramePositions.joint_placements`); None if not all-revolute."""
        kinematics = self._kinematics()
        return None if kinematics is None else kinematics.joint_placements(qs)

    def _kinematics(self):
        """The batched kinematics of the closure frames, or None if the model is not all-revolute."""
        if self._batch is None:
            from cmrobot.rigid.batch import BatchFramePositions

            self._batch = BatchFramePositions(self.model, self._frame_ids)
        return self._batch if self._batch.supported else None

    def _gaps_of(self, qs: np.ndarray, points: np.ndarray | None) -> np.ndarray:
        """Largest gap [m] of each configuration from the closure frames' world positions (k, frames, 3)."""
        worst = np.zeros(len(qs))
        if points is not None:
            worst = np.sqrt(((points[:, 0::2] - points[:, 1::2]) ** 2).sum(axis=2)).max(axis=1)
        for idx, coef, offset in self._couplings:
            worst = np.maximum(worst, np.abs(qs[:, idx] @ coef - offset))
        return worst

    @staticmethod
    def accepted(state: ClosureState, q: np.ndarray, theta: np.ndarray) -> ClosureState:
        """``state`` moved to ``q`` (checked closed by the caller) at ``theta`` [rad], keeping its
        linearisation (``q`` and ``theta`` are float arrays the caller does not modify afterwards)."""
        return ClosureState(q, theta, state.pinv, state.tangent, state.full_tangent)

    def _state(self, q, theta, pinv, tangent, prior: ClosureState | None = None) -> ClosureState:
        """A continuation state; the full tangent is reused from ``prior`` when its tangent is the same."""
        if prior is not None and prior.tangent is tangent:
            full = prior.full_tangent
        elif not self._direct or tangent is None:
            full = None
        else:  # dq/dtheta over all coordinates: one matmul per predicted pose
            full = np.zeros((self.model.nq, len(self.act_q)))
            full[self.act_q, np.arange(len(self.act_q))] = 1.0
            full[self.passive_v] = tangent
        return ClosureState(q, theta, pinv, tangent, full)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """d(residual)/dv at ``q`` (n_rows x nv)."""
        model, data = self.model, self._scratch()[0]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.zeros((self.n_rows, model.nv))
        frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for k, (f1, f2) in enumerate(self._pairs):
            jac[3 * k : 3 * k + 3] = (
                pin.getFrameJacobian(model, data, f1, frame)[:3] - pin.getFrameJacobian(model, data, f2, frame)[:3]
            )
        row = 3 * len(self._pairs)
        for k, (idx, coef, _) in enumerate(self._couplings):
            for i, c in zip(idx, coef):
                jac[row + k, self._v_of_q(i)] += c
        return jac

    def _v_of_q(self, iq: int) -> int:
        for j in range(1, self.model.njoints):
            joint = self.model.joints[j]
            if joint.idx_q == iq:
                return joint.idx_v
        raise ModelError(f"configuration index {iq} belongs to no one-DOF joint")

    def _linearise(self, q: np.ndarray):
        """Pseudo-inverse of the passive Jacobian and the tangent S = -J_p^+ J_a."""
        jac = self.jacobian(q)
        jp = jac[:, self.passive_v]
        normal = jp.T @ jp
        normal[np.diag_indices_from(normal)] += 1e-14 * max(1.0, np.trace(normal))
        pinv = np.linalg.solve(normal, jp.T)
        return pinv, -pinv @ jac[:, self.act_v]

    def _step(self, q: np.ndarray, dv: np.ndarray) -> np.ndarray:
        if self._direct:
            q[self.passive_v] += dv
            return q
        full = np.zeros(self.model.nv)
        full[self.passive_v] = dv
        return pin.integrate(self.model, q, full)

    # -- solving -------------------------------------------------------------------------
    def _newton(self, q: np.ndarray, pinv):
        err_prev = np.inf
        for it in range(self.max_iter + 1):
            r = self.residual(q)
            err = self._max_gap(r)
            if not np.isfinite(err):
                return q, err, it, pinv, False
            # accept only well inside the tolerance, so that round-off cannot
            # accumulate along a long sweep and joint angles are accurate too
            if err <= (0.1 if it == 0 else 0.01) * self.tol_m:
                return q, err, it, pinv, True
            if it == self.max_iter:
                break
            if pinv is None or err > 0.25 * err_prev:
                pinv, _ = self._linearise(q)
            q = self._step(q, -(pinv @ r))
            err_prev = err
        return q, err, self.max_iter, pinv, err <= self.tol_m

    def solve(self, theta: np.ndarray, guess: ClosureState | ClosureResult | np.ndarray | None = None) -> ClosureResult:
        """Close the loops for actuated angles ``theta`` [rad]: a function of the arguments only.

        Args:
            theta: Actuated joint angles in the order given at construction [rad].
            guess: Where to start: a :class:`ClosureState` or :class:`ClosureResult` of a
                previous solve (continuation from that pose: its tangent predictor, then
                Newton, subdividing the step from it if needed), or a configuration vector
                (closed at its own motor angles first, then continued from); default: the
                closed neutral configuration (the same start for every call).

        Raises:
            ClosureError: no convergence to ``tol_m`` even after subdividing the step.
        """
        theta = self._checked(theta, "theta")  # a copy: it is kept in the result's state
        if isinstance(guess, ClosureResult):
            guess = guess.state
        if isinstance(guess, ClosureState):
            self._check_state(guess, "guess")
            q = self.predict(theta, guess)
            if q is not None:  # fast path of a sweep: the tangent predictor is usually closed already
                err = self.gap(q)
                if err <= 0.1 * self.tol_m:
                    return ClosureResult(q.copy(), err, 0, self.accepted(guess, q, theta))
            return self._continue(guess, theta)
        if guess is None:
            start = self._cold_start()
            if isinstance(start, ClosureState):
                return self._continue(start, theta)
            return self._attempt_from(pin.neutral(self.model), theta, theta, None, None)
        start = np.array(self._checked(guess, "guess", self.model.nq), dtype=float)
        start_theta = start[self.act_q].copy()
        try:  # close the guess at its own motor angles first, then continue from it
            closed = self._attempt_from(start, start_theta, start_theta, None, None).state
        except ClosureError:  # the guess cannot be closed: Newton from it at the target itself
            return self._attempt_from(start, theta, theta, None, None)
        return self._continue(closed, theta)

    def solve_near(self, theta: np.ndarray, reference: ClosureState | ClosureResult) -> ClosureResult:
        """Close the loops at ``theta`` [rad] from ``reference``: its tangent predictor,
        accepted at the closure tolerance itself, else Newton with continuation from it. A sweep
        that closes every pose this way from one reference gets results that depend on the
        reference and ``theta`` only, not on the order in which it visits its poses.

        Raises:
            ClosureError: as :meth:`solve`; InputError: ``reference`` is not a solved state.
        """
        if isinstance(reference, ClosureResult):
            reference = reference.state
        if not isinstance(reference, ClosureState):
            raise InputError(f"reference {reference!r} must be the ClosureState (or ClosureResult) of a solved pose")
        self._check_state(reference, "reference")
        theta = self._checked(theta, "theta")
        q = self.predict(theta, reference)
        if q is not None:
            err = self.gap(q)
            if err <= self.tol_m:
                return ClosureResult(q, err, 0, self.accepted(reference, q, theta))
        return self._continue(reference, theta)

    def _check_state(self, state: ClosureState, name: str) -> None:
        if len(state.q) != self._nq or len(state.theta_rad) != self._n_act:
            raise InputError(f"{name} {state!r} is the state of another model (nq {state.q.size}, {state.theta_rad.size} "
                             f"actuated joints) than this solver's (nq {self.model.nq}, {len(self.act_q)} actuated joints)")

    def _cold_start(self) -> ClosureState | _NotClosable:
        """The neutral configuration closed at its own motor angles (computed once: it depends
        on the model only; two threads computing it at once get the same bits)."""
        cold = self._cold
        if cold is None:
            start = pin.neutral(self.model)
            start_theta = start[self.act_q].copy()
            try:
                cold = self._attempt_from(start, start_theta, start_theta, None, None).state
            except ClosureError:
                cold = _NotClosable()
            self._cold = cold
        return cold

    def _continue(self, state: ClosureState, theta: np.ndarray) -> ClosureResult:
        return self._attempt_from(state.q, state.theta_rad, theta, state.pinv, state.tangent, state)

    def _checked(self, values, name: str, size: int | None = None) -> np.ndarray:
        """A finite float vector of ``size`` entries (default: one per actuated joint)."""
        size = len(self.act_q) if size is None else size
        try:
            out = np.array(values, dtype=float).reshape(-1)
        except (TypeError, ValueError) as exc:
            raise InputError(f"{name} = {values!r} must be {size} numbers [rad]") from exc
        if out.size != size or not _all_finite(out):
            raise InputError(f"{name} = {np.asarray(values).tolist()!r} must be {size} finite numbers [rad]")
        return out

    def _attempt_from(self, q0, theta0, theta, pinv, tangent, prior: ClosureState | None = None) -> ClosureResult:
        if self.n_rows == 0:
            q = q0.copy()
            q[self.act_q] = theta
            state = self._state(q.copy(), np.array(theta, dtype=float), None, np.zeros((0, len(theta))))
            return ClosureResult(q, 0.0, 0, state)
        total_iterations = 0
        depth_steps = 1
        while depth_steps <= 256:
            q_base, theta_base, pinv_base, tangent_base = q0.copy(), theta0.copy(), pinv, tangent
            ok = True
            for k in range(1, depth_steps + 1):
                target = theta0 + (theta - theta0) * (k / depth_steps)
                q = q_base.copy()
                q[self.act_q] = target
                if tangent_base is not None:
                    q = self._step(q, tangent_base @ (target - theta_base))
                q, err, it, pinv_new, ok = self._newton(q, pinv_base)
                total_iterations += it
                if not ok:
                    break
                if pinv_new is not pinv_base or tangent_base is None or it > 1:
                    pinv_new, tangent_new = self._linearise(q)
                else:
                    tangent_new = tangent_base
                q_base, theta_base, pinv_base, tangent_base = q, target, pinv_new, tangent_new
            if ok:
                state = self._state(q_base, theta_base, pinv_base, tangent_base, prior)
                return ClosureResult(q_base.copy(), err, total_iterations, state)
            depth_steps *= 4
        raise ClosureError(
            f"closed-loop kinematics did not converge for actuated angles {np.round(theta, 12).tolist()} rad "
            f"(deg: {np.round(np.degrees(theta), 6).tolist()}): largest closure gap {err:.3e} m > "
            f"tolerance {self.tol_m:.1e} m after {total_iterations} iterations. The loops may not close for "
            f"these parameters (a link too short/long) or the pose is past a parallelogram singularity; "
            f"check the lengths or start from a nearby pose.",
            residual_m=err,
            theta_rad=theta,
        )


class PlacedSweep(NamedTuple):
    """A sweep closed by :func:`close_sequence_placed`.

    Attributes:
        q: The closed configurations (k, nq).
        worst_gap_m: The largest closure gap [m].
        rotation: World rotation of every joint's body, joint-major (njoints, k, 3, 3) (index 0:
            the universe), None if the model is not all-revolute.
        origin: World origin of every joint's body (njoints, k, 3) [m], None likewise.
    """

    q: np.ndarray
    worst_gap_m: float
    rotation: np.ndarray | None
    origin: np.ndarray | None


def close_sequence(solver: ClosureSolver, thetas: np.ndarray, *, start: ClosureState | ClosureResult | None = None) -> tuple[np.ndarray, float]:
    """Close the loops at a sequence of neighbouring motor angles (a sweep), each pose
    continuing from the one before it.

    The sequence is predicted from the last closed pose's tangent and its closure verified
    in one vectorised pass (:meth:`ClosureSolver.gaps`); a configuration that is not closed
    is solved by Newton with continuation and the rest predicted again from it, over a
    window of Newton solves that doubles while the predictor keeps failing (a non-ideal loop).

    Args:
        solver: The closure solver.
        thetas: Motor angles (k, n) [rad], neighbours following each other.
        start: The state to continue from (default: the solver's cold start, so that the
            result depends on ``thetas`` only).

    Returns:
        ``(qs, worst)``: the closed configurations (k, nq) and the largest closure gap [m].

    Raises:
        ClosureError: a configuration could not be closed.
    """
    qs, worst, _ = _sweep(solver, thetas, start, placed=False)
    return qs, worst


def close_sequence_placed(solver: ClosureSolver, thetas: np.ndarray, *,
                          start: ClosureState | ClosureResult | None = None) -> PlacedSweep:
    """:func:`close_sequence` (the same configurations, bit for bit) and the world placement of
    every joint's body at each closed configuration: for the poses the predictor closed, the
    placements its closure was verified with (:meth:`ClosureSolver.placed_gaps`, no second pass
    of the kinematics); for the poses Newton closed, the batched kinematics of their configurations.

    Raises:
        ClosureError: a configuration could not be closed.
    """
    qs, worst, runs = _sweep(solver, thetas, start, placed=True)
    if runs is None:
        return PlacedSweep(qs, worst, None, None)
    if len(runs) == 1 and runs[0][0] == 0 and runs[0][1].shape[1] == len(qs):
        return PlacedSweep(qs, worst, runs[0][1], runs[0][2])  # the common case: one verified pass, no copy
    covered = np.zeros(len(qs), bool)
    for first, rotation, _ in runs:
        covered[first : first + rotation.shape[1]] = True
    solved = np.flatnonzero(~covered)
    if solved.size:
        runs.append((solved, *solver.placements(qs[solved])))
    rotation = np.empty((solver.model.njoints, len(qs), 3, 3))
    origin = np.empty((solver.model.njoints, len(qs), 3))
    for rows, rot, pos in runs:
        where = rows if isinstance(rows, np.ndarray) else slice(rows, rows + rot.shape[1])
        rotation[:, where], origin[:, where] = rot, pos
    return PlacedSweep(qs, worst, rotation, origin)


def _sweep(solver: ClosureSolver, thetas: np.ndarray, start, *, placed: bool) -> tuple[np.ndarray, float, list | None]:
    """The loop of :func:`close_sequence`; with ``placed``, also the verified runs as
    ``[(first row, rotation, origin), ...]`` (None if the model has no batched kinematics)."""
    n = len(thetas)
    qs = np.empty((n, solver.model.nq))
    state = start.state if isinstance(start, ClosureResult) else start
    worst, done, window = 0.0, 0, 1
    runs: list | None = [] if placed else None
    while done < n:
        if solver.predict(thetas[done], state) is None:
            state = solver.solve(thetas[done], state).state  # no predictor yet: close this one by Newton
        predicted = solver.predict_many(thetas[done:], state)
        gaps, rotation, origin = _verify(solver, predicted, placed)
        if placed and gaps is None:
            runs = None
        # every prediction starts from the same closed configuration: no drift to guard
        # against, so they are accepted at the closure tolerance itself
        closed = np.zeros(n - done, bool) if gaps is None else gaps <= solver.tol_m
        run = int(np.argmin(closed)) if not closed.all() else closed.size
        if run > 0:
            qs[done : done + run] = predicted[:run]
            state = solver.accepted(state, predicted[run - 1].copy(), thetas[done + run - 1])
            worst = max(worst, float(gaps[:run].max()))
            if runs is not None:  # a part is copied, so that it does not hold the whole pass's arrays
                whole = run == len(predicted)
                runs.append((done, rotation if whole else rotation[:, :run].copy(), origin if whole else origin[:, :run].copy()))
            done += run
        window = 1 if run >= 64 else min(2 * window, 4096)
        for _ in range(min(window, n - done)):
            result = solver.solve(thetas[done], state)
            state = result.state
            qs[done] = result.q
            worst = max(worst, result.residual_m)
            done += 1
    return qs, worst, runs


def _verify(solver: ClosureSolver, predicted: np.ndarray | None, placed: bool) -> tuple:
    """``(gaps, rotation, origin)`` of the predicted configurations (Nones where not available)."""
    if predicted is None:
        return None, None, None
    if not placed:
        return solver.gaps(predicted), None, None
    found = solver.placed_gaps(predicted)
    return (None, None, None) if found is None else found
