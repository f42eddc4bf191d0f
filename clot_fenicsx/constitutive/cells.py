r"""Blood cells: compressible neo-Hookean solid with compaction point
(paper equ:free_energy_cell_eq_damage_free, equ:XI_lambda_cp_cell; docs/model.md reading 13,
taken literally: mu^m and lambda_l^m are not multiplied by n_0S, volumetric part
ln^2 J / 2 + xi).

    W_eq0^m = mu_m (I1 - 3)/2 - mu_m ln J + lambda_cp^m [ln^2 J / 2 + xi(J)]

Blood cells have no non-equilibrium branch (the paper neglects it).
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import NUMPY
from .compaction import cell_volumetric


@dataclass(frozen=True)
class BloodCells:
    mu: float  # MPa
    lambda_l: float  # MPa
    J_cp: float

    @classmethod
    def from_parameters(cls, p) -> BloodCells:
        return cls(mu=p.mu_m, lambda_l=p.lambda_m, J_cp=p.J_cp)

    def equilibrium_energy(self, I1, J, m=NUMPY):
        return (
            0.5 * self.mu * (I1 - 3.0)
            - self.mu * m.ln(J)
            + cell_volumetric(J, self.J_cp, self.lambda_l, m)
        )
