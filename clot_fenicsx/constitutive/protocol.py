r"""The material-model contract: what the solver asks of a constitutive model.

Every model (``ClotModel``, ``NeoHookeanSolid``) implements :class:`MaterialModel`, and the
rest of the package (forms, quadrature state, problem, time loop, contact, case driver,
benchmark) talks to a model through these members only; nothing outside ``constitutive/``
reads a model's parameter set. docs/model.md, "The material-model contract", describes them.

Besides the protocol this module holds the two small types it is written in:
:class:`InternalVariable` (declaration of an internal variable and its initial value) and
:class:`MaterialState` (the UFL description of one material point handed from
``material_state`` to the other members).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["InternalVariable", "MaterialModel", "MaterialState", "ReturnMap"]

#: initial values of internal variables by name: the identity tensor, one, zero
_INITIAL = {
    "identity": lambda shape: np.eye(shape[0]),
    "one": lambda shape: 1.0,
    "zero": lambda shape: 0.0,
}


@dataclass(frozen=True)
class InternalVariable:
    """Declaration of an internal variable stored at quadrature points."""

    name: str
    shape: tuple
    initial: str  # "identity" | "one" | "zero"
    description: str

    def __post_init__(self):
        if self.initial not in _INITIAL:
            raise ValueError(f"internal variable {self.name!r}: initial = {self.initial!r}; "
                             f"allowed: {', '.join(_INITIAL)}")

    def initial_value(self, num_points: int | None = None) -> np.ndarray:
        """The initial value (array of ``shape``), or ``num_points`` copies of it
        (shape ``(num_points, *shape)``)."""
        value = np.asarray(_INITIAL[self.initial](self.shape), dtype=np.float64)
        if num_points is None:
            return np.broadcast_to(value, self.shape).copy()
        return np.broadcast_to(value, (num_points, *self.shape))


@dataclass(frozen=True)
class MaterialState:
    """UFL expressions describing one material point (all 3D); the fields a model without
    internal variables does not have are None."""

    F: object  # 3x3 deformation gradient
    Cv_inv: object  # 3x3 inverse viscous right Cauchy-Green tensor (current iterate)
    lam_fm: object  # monomer stretch (current iterate)
    d: object  # damage
    J_cp_e: object  # elastic compaction point n_0S / J_v (lagged: start of step)
    d_switch: object = None  # damage deciding the broken-point switch (None: d)
    F_switch: object = None  # deformation gradient deciding the compression switches (None: F)


@runtime_checkable
class ReturnMap(Protocol):
    """The local update of a model's internal variables at every quadrature point, between
    two solves of the coupled problem (``clot_fenicsx.return_map.ClotReturnMap``)."""

    def update(self) -> Any:
        """One local pass from the current iterate of the unknowns; returns statistics with
        ``change``, the largest change of any internal variable, and ``iterations``, the
        local Newton iterations the pass took (the largest over the points; collective)."""
        ...


@runtime_checkable
class MaterialModel(Protocol):
    """The contract between a constitutive model and the solver (docs/model.md, "The
    material-model contract"). All UFL-valued members return expressions per unit
    *reference* mixture volume (MPa, 3D tensors); scalars are plain floats."""

    #: the internal variables stored at quadrature points (name, shape, initial value);
    #: empty for a model without internal variables
    internal_variables: tuple

    #: solid volume fraction n_0S of the reference state (-)
    n_0S: float

    def material_state(self, F, Ybar, current: dict, committed: dict, *, dt,
                       implicit_damage: bool = True, F_switch=None) -> MaterialState:
        """The material point of the forms of a time step: F (3x3 UFL), the nonlocal driving
        force ``Ybar``, the current and committed internal variables (name -> quadrature
        function), the time step ``dt`` (UFL, e.g. a ``fem.Constant``: rate-dependent local
        laws need it; nothing remembers it) and whether damage is a function of the unknown
        Ybar inside the Newton solve (``implicit_damage``) or its current iterate;
        ``F_switch``: the deformation gradient at which piecewise-constant switches of the
        model are evaluated (the committed one in the finite-element forms, so that they
        do not jump inside a Newton solve; None: ``F``)."""
        ...

    def effective_first_piola(self, s: MaterialState):
        """Effective first Piola stress P_E = dW/dF (3x3 UFL, MPa)."""
        ...

    def permeability_of(self, J):
        """Permeability k(J) of Darcy's law, mm^2/(MPa s) (UFL)."""
        ...

    def solid_fraction(self, J):
        """Current solid volume fraction n^S = n_0S / J (-)."""
        ...

    def mixture_density(self, J):
        """Density of the saturated mixture per unit current volume, n^S rho^SR + (1 - n^S)
        rho^FR (t/mm^3)."""
        ...

    def regularization(self, d):
        """The paper's nonlocal regularization c_d(d)/beta_d (mm^2) of the Ybar equation."""
        ...

    def nonlocal_source(self, s: MaterialState, guard):
        """The local driving force Y of the nonlocal equation (Ybar - Y) + ... = 0 (UFL, -):
        the model's Y_eqv with whatever caps the model applies to it. ``guard`` is a UFL zero
        that UFL does not fold away (e.g. ``fem.Constant(mesh, 0.0)``) for feasibility guards
        such as ``guard * sqrt(J - J_cp)``, NaN beyond the compaction point."""
        ...

    def breaking_weight_of(self, s: MaterialState):
        """Share w in [0, 1] of the point's solid that is broken (UFL; the float 0.0 for a
        model without broken points): the forms pose the Ybar equation in the reference
        configuration where w = 1."""
        ...

    def crack_drainage(self, s: MaterialState):
        """Coefficient c >= 0 (1/(MPa s), UFL) of a fluid exchange with the ambient, c p per
        unit reference volume and time, in the volume balance (broken points draining into
        the open crack); None for none."""
        ...

    def crack_storage(self, s: MaterialState):
        """Coefficient S >= 0 (1/MPa, UFL) of a storage S (p - p_n) per unit reference
        volume in the volume balance (the fluid of broken points held with a compliance);
        None for none."""
        ...

    def damage_energy_release(self, s: MaterialState):
        """The energy released per unit damage increase, Y^fib + Y^m = -(1/J) dW/dd (UFL,
        MPa: per unit current volume; the crack measures' dissipation); None for a model
        without damage."""
        ...

    def initial_moduli(self) -> tuple[float, float]:
        """(mu_0, lambda_0) in MPa: the small-strain shear modulus and Lame constant of the
        model's solid at its initial state (see the implementations for which state)."""
        ...

    @property
    def critical_damage(self) -> float | None:
        """Largest damage d_cri of the damage law (the crack measures compare d with
        fractions of it); None for a model without damage."""
        ...

    @property
    def nonlocal_length(self) -> float:
        """Nonlocal length l_0 = sqrt(c_d0/beta_d) of the undamaged material (mm)."""
        ...

    def parameter_dict(self) -> dict:
        """The parameters the model was built from, as a flat JSON-able dict (run metadata
        and checkpoint fingerprints)."""
        ...

    def make_return_map(self, state, F, Ybar, dt, F_switch=None) -> ReturnMap | None:
        """The local update of the internal variables ``state`` (an ``InternalState``) for
        the deformation gradient F, the nonlocal driving force Ybar and the time step dt
        (UFL/``fem.Constant``) of the forms, with the switches at ``F_switch`` as in
        ``material_state``; None for a model without internal variables."""
        ...
