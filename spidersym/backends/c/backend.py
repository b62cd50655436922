"""The C backend: the compiled parametric library, one parameter block per model, called through cffi."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from functools import cache

import numpy as np
from numpy.typing import NDArray

from ...errors import CodegenError
from ..base import Array, Backend, ContactCandidates, ContactIK, ModelLike, StanceLegs
from .binding import Binding, check, contiguous, item, load_binding, make_params

__all__ = ["CBackend", "PARALLEL_MIN"]

#: Batches at least this large are split over the cores (cffi releases the GIL during C calls).
PARALLEL_MIN = 20_000

_DOUBLES = "double[]"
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

    def _ptr(self, a: NDArray):
        return self._d("int[]" if a.dtype == np.intc else "double[]", a)

    #: ``rc``, a C function's return code, where it is no error; else the error (:func:`.binding.check`).
    check = staticmethod(check)

    def _batch(self, fn, what: str, head: tuple, n: int, arrays: list[tuple[NDArray, int]]) -> None:
        """``fn(P, *head, count, *pointers)`` over ``n`` items, one chunk per thread for large batches; ``arrays``
        pairs each array with its item size (in elements)."""
        pointers = [self._ptr(a) for a, _ in arrays]
        if n < self.parallel_min or self.workers == 1:
            self.check(fn(self.P, *head, n, *pointers), what)
            return
        bounds = np.linspace(0, n, self.workers + 1).astype(int)

        def chunk(i: int) -> int:
            lo, hi = int(bounds[i]), int(bounds[i + 1])
            return fn(self.P, *head, hi - lo, *(p + lo * size for p, (_, size) in zip(pointers, arrays)))

        for rc in _pool().map(chunk, range(self.workers)):
            self.check(rc, what)

    # ---------------------------------------------------------------- one leg, batched
    def leg_fk(self, leg: int, q: Array) -> Array:
        """See :meth:`Backend.leg_fk`."""
        if type(q) is _ND and q.dtype is _F64 and q.shape == (4,):  # one item: the fewest Python steps
            out = np.empty((4, 4))
            rc = self.lib.spidersym_leg_fk(self.P, leg, self.item(q), self._d(_DOUBLES, out))
            if rc:
                self.check(rc, "leg_fk")
            return out
        q = np.ascontiguousarray(q, dtype=np.float64)
        out = np.empty(q.shape[:-1] + (4, 4))
        self._batch(self.lib.spidersym_leg_fk_batch, "leg_fk", (leg,), q.size // 4, [(q, 4), (out, 16)])
        return out

    def leg_jacobian(self, leg: int, q: Array) -> tuple[Array, Array]:
        """See :meth:`Backend.leg_jacobian`."""
        if type(q) is _ND and q.dtype is _F64 and q.shape == (4,):  # one item: both Jacobians in one buffer
            out = np.empty((2, 3, 4))
            J = self._d(_DOUBLES, out)
            rc = self.lib.spidersym_leg_jacobian(self.P, leg, self.item(q), J, J + 12)
            if rc:
                self.check(rc, "leg_jacobian")
            return out[0], out[1]
        q = np.ascontiguousarray(q, dtype=np.float64)
        J = np.empty(q.shape[:-1] + (3, 4))
        Ja = np.empty(q.shape[:-1] + (3, 4))
        self._batch(self.lib.spidersym_leg_jacobian_batch, "leg_jacobian", (leg,), q.size // 4, [(q, 4), (J, 12), (Ja, 12)])
        return J, Ja

    def item(self, a: NDArray[np.float64]):
        """A ``double *`` to one item's float64 input (:func:`.binding.item`)."""
        return item(self.ffi, a)

    def leg_points(self, leg: int, q: Array) -> Array:
        """See :meth:`Backend.leg_points`."""
        q = np.ascontiguousarray(q, dtype=np.float64)
        out = np.empty(q.shape[:-1] + (4, 3))
        self._batch(self.lib.spidersym_leg_points_batch, "leg_points", (leg,), q.size // 4, [(q, 4), (out, 12)])
        return out

    def leg_approach(self, leg: int, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.leg_approach`."""
        lead = np.broadcast_shapes(np.shape(q)[:-1], np.shape(normal_body)[:-1])
        q, n = _c(q, lead, (4,)), _c(normal_body, lead, (3,))
        beta, gq, gw = np.empty(lead), np.empty(lead + (4,)), np.empty(lead + (3,))
        count = beta.size
        self._batch(self.lib.spidersym_leg_approach_batch, "leg_approach", (leg,), count, [(q, 4), (n, 3), (beta, 1), (gq, 4), (gw, 3)])
        return beta, gq, gw

    def legs_approach(self, legs, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.legs_approach`."""
        legs = np.ascontiguousarray(legs, dtype=np.intc)
        g = len(legs)
        q, n = _c(q, (g,), (4,)), _c(normal_body, (g,), (3,))
        beta, gq, gw = np.empty(g), np.empty((g, 4)), np.empty((g, 3))
        d = self._d
        rc = self.lib.spidersym_legs_approach(self.P, g, d("int[]", legs), d("double[]", q), d("double[]", n), d("double[]", beta),
                                             d("double[]", gq), d("double[]", gw))
        self.check(rc, "legs_approach")
        return beta, gq, gw

    def leg_gravity(self, leg: int, q: Array, gravity_body: Array) -> tuple[Array, Array]:
        """See :meth:`Backend.leg_gravity`."""
        lead = np.broadcast_shapes(np.shape(q)[:-1], np.shape(gravity_body)[:-1])
        q, g = _c(q, lead, (4,)), _c(gravity_body, lead, (3,))
        tau, moment = np.empty(lead + (4,)), np.empty(lead + (3,))
        self._batch(self.lib.spidersym_leg_gravity_batch, "leg_gravity", (leg,), tau.size // 4, [(q, 4), (g, 3), (tau, 4), (moment, 3)])
        return tau, moment

    def leg_ik(self, leg: int, p: Array, phi: Array) -> tuple[Array, NDArray[np.bool_]]:
        """See :meth:`Backend.leg_ik`."""
        if type(phi) is float and type(p) is _ND and p.dtype is _F64 and p.shape == (3,):  # one item
            q, valid = np.empty((4, 4)), np.empty(4, dtype=np.intc)
            rc = self.lib.spidersym_leg_ik(self.P, leg, self.item(p), phi, self._d(_DOUBLES, q), self._d("int[]", valid))
            if rc < 0:
                self.check(rc, "leg_ik")
            return q, valid.astype(bool)
        lead = np.broadcast_shapes(np.shape(p)[:-1], np.shape(phi))
        p, ph = _c(p, lead, (3,)), _c(phi, lead, ())
        q = np.empty(lead + (4, 4))
        valid = np.empty(lead + (4,), dtype=np.intc)
        self._batch(self.lib.spidersym_leg_ik_batch, "leg_ik", (leg,), ph.size, [(p, 3), (ph, 1), (q, 16), (valid, 4)])
        return q, valid.astype(bool)

    def pitch(self, leg: int, p: Array, beta: Array, normal_body: Array) -> tuple[Array, NDArray[np.bool_]]:
        """See :meth:`Backend.pitch`."""
        lead = np.broadcast_shapes(np.shape(p)[:-1], np.shape(beta), np.shape(normal_body)[:-1])
        p, b, n = _c(p, lead, (3,)), _c(beta, lead, ()), _c(normal_body, lead, (3,))
        phi = np.empty(lead + (2,))
        valid = np.empty(lead, dtype=np.intc)
        self._batch(self.lib.spidersym_pitch_batch, "pitch", (leg,), b.size, [(p, 3), (b, 1), (n, 3), (phi, 2), (valid, 1)])
        return phi, valid.astype(bool)

    def _contact_inputs(self, T, p, beta, normal):
        lead = np.broadcast_shapes(np.shape(T)[:-2], np.shape(p)[:-1], np.shape(beta), np.shape(normal)[:-1])
        return lead, [(_c(T, lead, (4, 4)), 16), (_c(p, lead, (3,)), 3), (_c(beta, lead, ()), 1), (_c(normal, lead, (3,)), 3)]

    def contact_ik_candidates(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactCandidates:
        """See :meth:`Backend.contact_ik_candidates`."""
        lead, inputs = self._contact_inputs(T, p, beta, normal)
        q, sph = np.empty(lead + (8, 4)), np.empty(lead + (8, 3))
        valid, inside = np.empty(lead + (8,), dtype=np.intc), np.empty(lead + (8,), dtype=np.intc)
        count = int(np.prod(lead, dtype=np.int64))
        outputs = [(q, 32), (sph, 24), (valid, 8), (inside, 8)]
        self._batch(self.lib.spidersym_contact_ik_candidates_batch, "contact_ik_candidates", (leg,), count, inputs + outputs)
        return ContactCandidates(q, sph, valid.astype(bool), inside.astype(bool))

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
            rc = self.lib.spidersym_contact_ik(self.P, leg, Tc, pc, beta, nc, o, o + 4, pick)
            if rc < 0:
                self.check(rc, "contact_ik")
            return _tuple(ContactIK, (out[:4], out[4:], pick[0], rc))  # the candidate and the status as ints
        lead, inputs = self._contact_inputs(T, p, beta, normal)
        q, sph = np.empty(lead + (4,)), np.empty(lead + (3,))
        cand, status = np.empty(lead, dtype=np.intc), np.empty(lead, dtype=np.intc)
        count = int(np.prod(lead, dtype=np.int64))
        outputs = [(q, 4), (sph, 3), (cand, 1), (status, 1)]
        self._batch(self.lib.spidersym_contact_ik_batch, "contact_ik", (leg,), count, inputs + outputs)
        return ContactIK(q, sph, cand, status)

    def stance_tangent(self, leg: int, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.stance_tangent`."""
        lead = np.broadcast_shapes(np.shape(q)[:-1], np.shape(normal_body)[:-1])
        q, n = _c(q, lead, (4,)), _c(normal_body, lead, (3,))
        tangent, beta, cond = np.empty(lead + (4,)), np.empty(lead), np.empty(lead)
        outputs = [(q, 4), (n, 3), (tangent, 4), (beta, 1), (cond, 1)]
        self._batch(self.lib.spidersym_stance_tangent_batch, "stance_tangent", (leg,), beta.size, outputs)
        return tangent, beta, cond

    def stance_tangents(self, legs, q: Array, normal_body: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.stance_tangents`."""
        legs = np.ascontiguousarray(legs, dtype=np.intc)
        g = len(legs)
        q, n = _c(q, (g,), (4,)), _c(normal_body, (g,), (3,))
        tangent, beta, cond = np.empty((g, 4)), np.empty(g), np.empty(g)
        d = self._d
        rc = self.lib.spidersym_stance_tangents(self.P, g, d("int[]", legs), d("double[]", q), d("double[]", n),
                                               d("double[]", tangent), d("double[]", beta), d("double[]", cond))
        self.check(rc, "stance_tangents")
        return tangent, beta, cond

    # ---------------------------------------------------------------- every leg
    def robot_fk(self, Q: Array) -> Array:
        """See :meth:`Backend.robot_fk`."""
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        n = self.model.n_legs
        feet = np.empty(Q.shape[:-1] + (3,))
        self._batch(self.lib.spidersym_robot_fk_batch, "robot_fk", (), Q.size // (4 * n), [(Q, 4 * n), (feet, 3 * n)])
        return feet

    def robot_points(self, Q: Array) -> Array:
        """See :meth:`Backend.robot_points`."""
        n = self.model.n_legs
        Q = np.ascontiguousarray(Q, dtype=np.float64)
        out = np.empty(Q.shape[:-1] + (4, 3))
        if Q.shape == (n, 4):  # one pose (a result's check, every tick): no batch machinery
            d = self._d
            self.check(self.lib.spidersym_robot_points_batch(self.P, 1, d(_DOUBLES, Q), d(_DOUBLES, out)), "robot_points")
            return out
        self._batch(self.lib.spidersym_robot_points_batch, "robot_points", (), Q.size // (4 * n), [(Q, 4 * n), (out, 12 * n)])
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
