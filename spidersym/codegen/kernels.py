"""The kernels the runtime evaluates: which symbolic program, its inputs in order, its outputs.

One list for every generator: the NumPy kernels of :mod:`spidersym.backends.numpy` and the CasADi
functions behind the C library of :mod:`spidersym.backends.c` both read it. The model's constants
(``lengths``, and the link ``masses`` of :func:`~spidersym.symbolic.chain.leg_gravity_program`) are the
last inputs of every kernel, so that a specialised build (constants folded in) keeps the others' order.
CasADi matrices are column-major; a kernel's ``row_major`` inputs and outputs are stored transposed in C, so
that the C API passes its row-major matrices straight through. In C, the mount angle ``theta0`` is given as its
direction ``mount = (cos theta0, sin theta0)`` (:func:`spidersym.codegen.c_sources.mount_direction_program`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

from ..symbolic import chain as chain
from ..symbolic import ik
from ..symbolic.program import Program

__all__ = ["Input", "Kernel", "KERNELS", "C_KERNELS", "MODEL_INPUTS"]

#: Input groups that hold model constants (folded in by a specialised build).
MODEL_INPUTS = ("lengths", "masses")


@dataclass(frozen=True)
class Input:
    """A kernel input: program input group ``group`` as a ``rows x cols`` matrix (column-major)."""

    group: str
    rows: int
    cols: int = 1


@dataclass(frozen=True)
class Kernel:
    """One generated function.

    Attributes:
        name: the kernel's name (C: ``spidersym_k_<name>``; NumPy: ``kernels.<name>``).
        program: builds the symbolic program (cached by :mod:`spidersym.symbolic`).
        inputs: the inputs in argument order, model constants last.
        outputs: program outputs the C function returns (NumPy returns every output).
        in_c: whether the C library has it (the C API's functions call it).
        row_major: the inputs and outputs the C kernel stores row-major (as the C API does), the others
            column-major.
    """

    name: str
    program: Callable[[], Program]
    inputs: tuple[Input, ...]
    outputs: tuple[str, ...]
    in_c: bool = True
    row_major: tuple[str, ...] = ()


_T0, _Q, _L = Input("theta0", 1), Input("q", 4), Input("lengths", 4)
_CONTACT = (Input("T_world_body", 4, 4), _T0, Input("p_world", 3), Input("beta", 1), Input("normal", 3), _L)

#: Every kernel, in file order.
KERNELS: tuple[Kernel, ...] = (
    Kernel("leg_fk", chain.leg_fk_program, (_T0, _Q, _L), ("T",), row_major=("T",)),
    Kernel("leg_jacobian", chain.leg_jacobian_program, (_T0, _Q, _L), ("J", "Ja"), row_major=("J", "Ja")),
    Kernel("leg_points", chain.leg_points_program, (_T0, _Q, _L), ("points",), row_major=("points",)),
    Kernel("leg_approach", chain.leg_approach_program, (_T0, _Q, Input("normal", 3), _L), ("beta", "grad_q", "grad_w")),
    Kernel(
        "leg_gravity", chain.leg_gravity_program, (_T0, _Q, Input("gravity", 3), _L, Input("masses", 3)), ("tau", "moment")
    ),
    Kernel("leg_ik", ik.leg_ik_program, (_T0, Input("p", 3), Input("phi", 1), _L), ("q", "valid")),
    Kernel("pitch", ik.pitch_program, (_T0, Input("p", 3), Input("beta", 1), Input("normal", 3), _L), ("phi", "valid")),
    *(
        Kernel(f"contact_ik_{c}", partial(ik.contact_ik_program, c), _CONTACT, ("q", "spherical", "valid"),
               row_major=("T_world_body",))
        for c in range(ik.N_CANDIDATES)
    ),
    Kernel("contact_ik_all", ik.contact_ik_all_program, _CONTACT, ("q", "spherical", "valid"), row_major=("T_world_body",)),
    Kernel(
        "stance_tangent", chain.stance_tangent_program, (_T0, _Q, Input("normal", 3), _L), ("tangent", "beta", "conditioning")
    ),
    Kernel("plane_frame", ik.plane_frame_program, (Input("normal", 3),), ("R",), in_c=False),
    Kernel("zyz", ik.zyz_program, (Input("R", 9),), ("angles",), in_c=False),
    Kernel("spherical", chain.spherical_rotation_program, (Input("angles", 3),), ("R",), in_c=False),
    Kernel("leg_contact_frames", chain.leg_contact_frames_program, (_T0, _Q, Input("spherical", 3), _L),
           tuple(f"F{i}" for i in range(7)), in_c=False),
)

#: The kernels of the C library.
C_KERNELS: tuple[Kernel, ...] = tuple(k for k in KERNELS if k.in_c)
