"""The NumPy backend: the generated kernels of :mod:`spidersym.kernels`, broadcasting.

Every kernel of the signature table runs through :meth:`NumpyBackend._evaluate` (its generated NumPy kernel, read off
the table's row); the methods written here are the twins of the templates' C (the contact IK's candidates and
preference rule, the robot's functions, the stance legs)."""

from __future__ import annotations

import numpy as np

from ...kernels import kernel
from ...pose import angle_difference
from ..base import Array, Backend, ContactCandidates, ContactIK, ModelLike, StanceLegs, Status, beta_room, check_legs
from ..kernel_calls import KernelCall

__all__ = ["NumpyBackend"]


def _column_major(T: Array) -> Array:
    """``(..., 4, 4)`` transforms as ``(..., 16)`` column-major rows (the kernels' order)."""
    T = np.asarray(T, dtype=np.float64)
    return np.swapaxes(T, -1, -2).reshape(T.shape[:-2] + (16,))


class NumpyBackend(Backend):
    """Every kernel evaluated by NumPy on arrays of any leading shape (the reference for the C backend)."""

    kind = "numpy"

    def __init__(self, model: ModelLike):
        super().__init__(model)
        self._theta0 = np.array(model.mount_angles, dtype=np.float64)
        self._lengths = np.array(model.lengths, dtype=np.float64)
        self._masses = np.array(model.link_masses, dtype=np.float64)

    def _evaluate(self, call: KernelCall, head: tuple, inputs: tuple) -> tuple:
        """See :meth:`Backend._evaluate`: the row's generated kernel, broadcasting (a leg index may be an array of
        them); a row of hand-written C is this backend's method of its name."""
        if not call.base.kernel:
            out = getattr(self, call.name)(*head, *inputs)
            return tuple(out) if isinstance(out, tuple) else (out,)
        n_legs = self.model.n_legs
        theta0 = self._theta0[np.asarray(head[0], dtype=np.intp)] if head else self._theta0
        lead = np.broadcast_shapes(call.lead(inputs, n_legs), np.shape(theta0))
        given = {"theta0": theta0, "lengths": self._lengths, "masses": self._masses}
        for (a, item), v in zip(call.plan(n_legs).inputs, inputs):
            given[a.kernel_name] = np.asarray(v, dtype=np.float64)[..., None] if not item else v
        k = kernel(call.base.kernel)
        out = k(*(given[group] for group, _ in k.groups))
        result = []
        for a, item, _ in call.plan(n_legs).outputs:
            x = np.swapaxes(out[a.kernel_name], -1, -2) if a.transposed else out[a.kernel_name]
            x = x.reshape(lead + item)
            result.append(x > 0.5 if a.flag else x)
        return tuple(result)

    def contact_ik_candidates(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactCandidates:
        """See :meth:`Backend.contact_ik_candidates`."""
        check_legs("contact_ik", leg, self.model.n_legs)
        out = kernel("contact_ik_all")(_column_major(T), self._theta0[leg], p, beta, normal, self._lengths)
        q = np.swapaxes(out["q"], -1, -2)
        valid = out["valid"] > 0.5
        inside = valid & ((q >= self.model.lower) & (q <= self.model.upper)).all(axis=-1)
        return ContactCandidates(q, np.swapaxes(out["spherical"], -1, -2), valid, inside)

    def contact_ik(self, leg: int, T: Array, p: Array, beta: Array, normal: Array) -> ContactIK:
        """See :meth:`Backend.contact_ik`."""
        c = self.contact_ik_candidates(leg, T, p, beta, normal)
        any_inside, any_valid = c.inside.any(axis=-1), c.valid.any(axis=-1)
        pick = np.where(any_inside, np.argmax(c.inside, axis=-1), np.where(any_valid, np.argmax(c.valid, axis=-1), 0))
        status = np.where(any_inside, Status.OK, np.where(any_valid, Status.LIMITS, Status.UNREACHABLE))
        q = np.take_along_axis(c.q, pick[..., None, None], axis=-2)[..., 0, :]
        sph = np.take_along_axis(c.spherical, pick[..., None, None], axis=-2)[..., 0, :]
        return ContactIK(q, sph, pick.astype(np.intc), status.astype(np.intc))

    def robot_fk(self, Q: Array) -> Array:
        """See :meth:`Backend.robot_fk`."""
        return kernel("leg_fk")(self._theta0, Q, self._lengths)["T"][..., :3, 3]

    def robot_kinematics(self, Q: Array) -> tuple[Array, Array, Array]:
        """See :meth:`Backend.robot_kinematics`."""
        T = kernel("leg_fk")(self._theta0, Q, self._lengths)["T"]
        out = kernel("leg_jacobian")(self._theta0, Q, self._lengths)
        return T, out["J"], out["Ja"]

    def robot_gravity(self, Q: Array, gravity_body: Array) -> tuple[Array, Array]:
        """See :meth:`Backend.robot_gravity`."""
        out = kernel("leg_gravity")(self._theta0, Q, self._lengths, self._masses, gravity_body)
        mass = self.model.body_mass + self.model.n_legs * float(self._masses.sum())
        return out["tau"], out["moment"].sum(axis=-2) / mass

    def stance_legs(
        self, legs, candidates, T, p, beta, normals, q_ref=None, max_jump: float = np.inf, margin: float = 0.0,
        trust: float = np.inf, min_conditioning: float = 0.0,
    ) -> StanceLegs:
        """See :meth:`Backend.stance_legs`."""
        check_legs("stance_legs", legs, self.model.n_legs)
        legs = np.asarray(legs, dtype=np.intp)
        g = len(legs)
        cand = self.contact_ik_candidates(legs, T, p, beta, normals)
        rows = np.arange(g)
        pick = np.asarray(candidates, dtype=np.intp)
        q = cand.q[rows, pick]
        ok = cand.inside[rows, pick]
        if q_ref is not None:
            ok = ok & (np.abs(angle_difference(q, q_ref)) < max_jump).all(axis=-1)
        n_body = np.asarray(normals) @ np.asarray(T)[:3, :3]
        tangent, beta_q, conditioning = self.stance_tangent(legs, q, n_body)
        ok = ok & (conditioning > min_conditioning) & np.isfinite(tangent).all(axis=-1)
        room = beta_room(self.model.lower, self.model.upper, q, tangent, margin, trust)
        return StanceLegs(q, ok, tangent, beta_q, conditioning, room, int(ok.sum()))
