"""The C backend: the compiled parametric library, one parameter block per model, called through cffi.

Every kernel of the signature table runs through :meth:`CBackend._evaluate` (its batch form's C loop); the methods
written here are the fast paths of one item (``leg_fk``, ``leg_jacobian``, ``leg_ik``, ``contact_ik``: a model's
single call), of one robot's stance (``legs_approach``, ``stance_tangents``: the solvers' iterations) and the robot's
functions of the templates' C."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from math import prod

import numpy as np
from numpy.typing import NDArray

from ...errors import CodegenError
from ..base import Array, Backend, ContactCandidates, ContactIK, ModelLike, StanceLegs, check_legs
from ..kernel_calls import KernelCall
from .binding import Binding, check, contiguous, item, load_binding, make_params

__all__ = ["CBackend", "PARALLEL_MIN"]

#: Batches at least this large are split over the cores (cffi releases the GIL during C calls).
PARALLEL_MIN = 20_000

_DOUBLES, _INTS = "double[]", "int[]"
_ND, _F64, _INTC, _tuple = np.ndarray, np.dtype(np.float64), np.dtype(np.intc), tuple.__new__


def _c(a, lead: tuple[int, ...], tail: tuple[int, ...]) -> NDArray[np.float64]:
    """``a`` as a C-contiguous float64 array of shape ``lead + tail`` (:func:`.binding.contiguous`)."""
    return contiguous(a, _F64, lead + tail)


@cache
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=max(1, os.cpu_count() or 1), thread_name_prefix="spidersym-c")


class CBackend(Backend):
    """Kernels of the compiled C library for one model (see :class:`~spidersym.backends.Backend`).

    Args:
        model: the model.
        binding: the loaded build (default: :func:`~spidersym.backends.c.binding.load_binding`, compiling it once
            per machine where needed).
        parallel_min: batches of at least this many items are split over the cores.
        workers: threads of a split batch (default: the cores).
    """

    kind = "c"
    checks_inputs = True  # (the C API's EINPUT, see spidersym.backends.c.signatures)

    def __init__(self, model: ModelLike, binding: Binding | None = None, *, parallel_min: int = PARALLEL_MIN,
                 workers: int | None = None):
        super().__init__(model)
        self.binding = binding or load_binding()
        self.ffi, self.lib = self.binding.ffi, self.binding.lib
        self.P = make_params(self.binding, model)
        if self.lib.spidersym_check_params(self.P) != 0:
            raise CodegenError("the C backend refused the model's parameters (spidersym_check_params)")
        self.parallel_min = parallel_min
        self.workers = workers or max(1, os.cpu_count() or 1)
        self._d = self.ffi.from_buffer
        self._functions: dict[str, object] = {}

    #: ``rc``, a C function's return code, where it is no error; else the error (:func:`.binding.check`).
    check = staticmethod(check)

    def _batch(self, fn, what: str, head: tuple, n: int, pointers: list, sizes) -> None:
        """``fn(P, *head, n, *pointers)`` over ``n`` items, one chunk per thread for large batches; ``sizes``: each
        pointer's item length (in elements)."""
        if n < self.parallel_min or self.workers == 1:
            rc = fn(self.P, *head, n, *pointers)
            if rc:
                self.check(rc, what)
            return
        bounds = np.linspace(0, n, self.workers + 1).astype(int)

        def chunk(i: int) -> int:
            lo, hi = int(bounds[i]), int(bounds[i + 1])
            return fn(self.P, *head, hi - lo, *(p + lo * size for p, size in zip(pointers, sizes)))

        for rc in _pool().map(chunk, range(self.workers)):
            self.check(rc, what)

    def _evaluate(self, call: KernelCall, head: tuple, inputs: tuple) -> tuple:
        """See :meth:`Backend._evaluate`: the form's C loop over contiguous buffers, split over the cores when large."""
        n_legs = self.model.n_legs
        plan, lead = call.plan(n_legs), call.lead(inputs, n_legs)
        d = self._d
        if call.over_legs:  # the legs first, one per item
            legs = head[0]
            if np.shape(legs) != lead:
                lead = np.broadcast_shapes(lead, np.shape(legs))
            pointers, sizes, head = [d(_INTS, contiguous(legs, _INTC, lead, "legs"))], (1, *plan.sizes), ()
        else:
            pointers, sizes = [], plan.sizes
        for (a, shape), t, v in zip(plan.inputs, plan.input_types, inputs):
            pointers.append(d(_INTS if t is _INTC else _DOUBLES, contiguous(v, t, lead + shape, a.name)))
        outputs = [np.empty(lead + shape, dtype=t) for _, shape, t in plan.outputs]
        pointers += [d(_INTS if o.dtype is _INTC else _DOUBLES, o) for o in outputs]  # (a buffer keeps its array alive)
        fn = self._functions.get(call.form.name)
        if fn is None:
            fn = self._functions[call.form.name] = getattr(self.lib, f"spidersym_{call.form.name}")
        self._batch(fn, call.name, head, prod(lead), pointers, sizes)
        if True in plan.flags:
            return tuple(o.astype(bool) if f else o for f, o in zip(plan.flags, outputs))
        return tuple(outputs)

    # ---------------------------------------------------------------- one leg: the fast paths of one item
    def _legs(self, name: str, legs) -> None:
        """The error of a fast path's bad leg index, as :meth:`Backend.kernel` names it (none where they are good)."""
        check_legs(name, legs, self.model.n_legs)

    def leg_fk(self, leg: int, q: Array) -> Array:
        """See :meth:`Backend.leg_fk`."""
        if type(q) is _ND and q.dtype is _F64 and q.shape == (4,):  # one item: the fewest Python steps
            out = np.empty((4, 4))
            try:
                rc = self.lib.spidersym_leg_fk(self.P, leg, self.item(q), self._d(_DOUBLES, out))
            except (TypeError, OverflowError):  # (a leg index that is no integer, or past a C int)
                self._legs("leg_fk", leg)
                raise
            if rc:
                self._legs("leg_fk", leg)
                self.check(rc, "leg_fk")
            return out
        return self.kernel("leg_fk", leg, q)

    def leg_jacobian(self, leg: int, q: Array) -> tuple[Array, Array]:
        """See :meth:`Backend.leg_jacobian`."""
        if type(q) is _ND and q.dtype is _F64 and q.shape == (4,):  # one item: both Jacobians in one buffer
            out = np.empty((2, 3, 4))
            J = self._d(_DOUBLES, out)
            try:
                rc = self.lib.spidersym_leg_jacobian(self.P, leg, self.item(q), J, J + 12)
            except (TypeError, OverflowError):
                self._legs("leg_jacobian", leg)
                raise
            if rc:
                self._legs("leg_jacobian", leg)
                self.check(rc, "leg_jacobian")
            return out[0], out[1]
        return self.kernel("leg_jacobian", leg, q)

    def item(self, a: NDArray[np.float64]):
        """A ``double *`` to one item's float64 input (:func:`.binding.item`)."""
        return item(self.ffi, a)

    def leg_ik(self, leg: int, p: Array, phi: Array) -> tuple[Array, NDArray[np.bool_]]:
        """See :meth:`Backend.leg_ik`."""
        if type(phi) is float and type(p) is _ND and p.dtype is _F64 and p.shape == (3,):  # one item
            q, valid = np.empty((4, 4)), np.empty(4, dtype=np.intc)
            try:
                rc = self.lib.spidersym_leg_ik(self.P, leg, self.item(p), phi, self._d(_DOUBLES, q), self._d("int[]", valid))
            except (TypeError, OverflowError):
                self._legs("leg_ik", leg)
                raise
            if rc < 0:
                self._legs("leg_ik", leg)
                self.check(rc, "leg_ik")
            return q, valid.astype(bool)
        return self.kernel("leg_ik", leg, p, phi)

    def legs_approach(self, legs, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.legs_approach` (one robot's stance, every SQP iteration: the fewest Python steps)."""
        if not (type(legs) is _ND and legs.dtype == np.intc):
            self._legs("legs_approach", legs)
        legs = np.ascontiguousarray(legs, dtype=np.intc)
        g, d = len(legs), self._d
        q, n = _c(q, (g,), (4,)), _c(normal_body, (g,), (3,))
        beta, gq, gw = np.empty(g), np.empty((g, 4)), np.empty((g, 3))
        rc = self.lib.spidersym_legs_approach(self.P, g, d(_INTS, legs), d(_DOUBLES, q), d(_DOUBLES, n), d(_DOUBLES, beta),
                                             d(_DOUBLES, gq), d(_DOUBLES, gw))
        if rc:
            self._legs("legs_approach", legs)
            self.check(rc, "legs_approach")
        return beta, gq, gw

    def stance_tangents(self, legs, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.stance_tangents` (one robot's stance, every held iteration: the fewest Python steps)."""
        if not (type(legs) is _ND and legs.dtype == np.intc):
            self._legs("stance_tangents", legs)
        legs = np.ascontiguousarray(legs, dtype=np.intc)
        g, d = len(legs), self._d
        q, n = _c(q, (g,), (4,)), _c(normal_body, (g,), (3,))
        tangent, beta, cond = np.empty((g, 4)), np.empty(g), np.empty(g)
        rc = self.lib.spidersym_stance_tangents(self.P, g, d(_INTS, legs), d(_DOUBLES, q), d(_DOUBLES, n),
                                               d(_DOUBLES, tangent), d(_DOUBLES, beta), d(_DOUBLES, cond))
        if rc:
            self._legs("stance_tangents", legs)
            self.check(rc, "stance_tangents")
        return tangent, beta, cond

    def contact_ik_candidates(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactCandidates:
        """See :meth:`Backend.contact_ik_candidates`."""
        return ContactCandidates(*self.kernel("contact_ik_candidates", leg, T, p, beta, normal))

    def contact_ik(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactIK:
        """See :meth:`Backend.contact_ik`."""
        if (type(beta) is float and type(T) is _ND and type(p) is _ND and type(normal) is _ND and T.dtype is _F64
                and p.dtype is _F64 and normal.dtype is _F64 and T.shape == (4, 4) and p.shape == normal.shape == (3,)):
            d, c = self._d, np.ascontiguousarray  # one item
            try:
                Tc, pc, nc = d(_DOUBLES, T), d(_DOUBLES, p), d(_DOUBLES, normal)
            except ValueError:  # a strided view among them (cffi takes contiguous buffers only)
                Tc, pc, nc = d(_DOUBLES, c(T)), d(_DOUBLES, c(p)), d(_DOUBLES, c(normal))
            out, pick = np.empty(7), self.ffi.new("int *")  # q and spherical in one buffer
            o = d(_DOUBLES, out)
            try:
                rc = self.lib.spidersym_contact_ik(self.P, leg, Tc, pc, beta, nc, o, o + 4, pick)
            except (TypeError, OverflowError):
                self._legs("contact_ik", leg)
                raise
            if rc < 0:
                self._legs("contact_ik", leg)
                self.check(rc, "contact_ik")
            return _tuple(ContactIK, (out[:4], out[4:], pick[0], rc))  # the candidate and the status as ints
        return ContactIK(*self.kernel("contact_ik", leg, T, p, beta, normal))

    # ---------------------------------------------------------------- every leg
    def robot_fk(self, Q: Array) -> Array:
        """See :meth:`Backend.robot_fk`."""
        n = self.model.n_legs
        if type(Q) is _ND and Q.dtype is _F64 and Q.shape == (n, 4) and Q.flags.c_contiguous:  # one pose (a result's check)
            feet = np.empty((n, 3))
            rc = self.lib.spidersym_robot_fk(self.P, self._d(_DOUBLES, Q), self._d(_DOUBLES, feet))
            if rc:
                self.check(rc, "robot_fk")
            return feet
        return self.kernel("robot_fk", Q)

    def robot_points(self, Q: Array) -> Array:
        """See :meth:`Backend.robot_points`."""
        n = self.model.n_legs
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        out = np.empty(Q.shape[:-1] + (4, 3))
        if Q.shape == (n, 4):  # one pose (a result's check, every tick): no batch machinery
            d = self._d
            self.check(self.lib.spidersym_robot_points_batch(self.P, 1, d(_DOUBLES, Q), d(_DOUBLES, out)), "robot_points")
            return out
        self._batch(self.lib.spidersym_robot_points_batch, "robot_points", (), Q.size // (4 * n),
                    [self._d(_DOUBLES, Q), self._d(_DOUBLES, out)], (4 * n, 12 * n))
        return out

    def robot_kinematics(self, Q: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.robot_kinematics`."""
        n = self.model.n_legs
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        T, J, Ja = np.empty((n, 4, 4)), np.empty((n, 3, 4)), np.empty((n, 3, 4))
        d = self._d
        self.check(self.lib.spidersym_robot_kinematics(self.P, d("double[]", Q), d("double[]", T), d("double[]", J), d("double[]", Ja)), "robot_kinematics")
        return T, J, Ja

    def robot_gravity(self, Q: Array, gravity_body: Array) -> tuple[Array, Array]:
        """See :meth:`Backend.robot_gravity`."""
        n = self.model.n_legs
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        g = np.ascontiguousarray(gravity_body, dtype=np.float64)
        tau, com = np.empty((n, 4)), np.empty(3)
        d = self._d
        self.check(self.lib.spidersym_robot_gravity(self.P, d("double[]", Q), d("double[]", g), d("double[]", tau), d("double[]", com)), "robot_gravity")
        return tau, com

    def stance_legs(
        self, legs, candidates, T, p, beta, normals, q_ref=None, max_jump: float = np.inf, margin: float = 0.0,
        trust: float = np.inf, min_conditioning: float = 0.0,
    ) -> StanceLegs:
        """See :meth:`Backend.stance_legs`."""
        if not (type(legs) is _ND and legs.dtype == _INTC and legs.flags.c_contiguous):
            self._legs("stance_legs", legs)
            legs = np.ascontiguousarray(legs, dtype=np.intc)
        g = len(legs)
        cand = contiguous(candidates, _INTC, (g,), "candidates")
        T = _c(T, (), (4, 4))
        p, b, n = _c(p, (g,), (3,)), _c(beta, (g,), ()), _c(normals, (g,), (3,))
        # one buffer: q, tangent (g, 4); then beta, conditioning, room low, room high (g,)
        out, ok = np.empty((12, g)), np.empty(g, dtype=np.intc)
        d = self._d
        o = d(_DOUBLES, out)
        ref = self.ffi.NULL if q_ref is None else d(_DOUBLES, _c(q_ref, (g,), (4,)))
        rc = self.lib.spidersym_stance_legs(
            self.P, g, d("int[]", legs), d("int[]", cand), d(_DOUBLES, T), d(_DOUBLES, p), d(_DOUBLES, b),
            d(_DOUBLES, n), ref, max_jump, margin, trust, min_conditioning,
            o, d("int[]", ok), o + 4 * g, o + 8 * g, o + 9 * g, o + 10 * g, o + 11 * g,
        )
        if rc < 0:
            self.check(rc, "stance_legs")
        legs_q = out[:8].reshape(2, g, 4)
        return StanceLegs(legs_q[0], ok != 0, legs_q[1], out[8], out[9], out[10:].T, rc)
