"""Acceleration of the staggered fixed point between the SNES solve of (u, p, Ybar) and the
local update of the internal variables (used by ``simulation.Simulation``)."""

from __future__ import annotations

import numpy as np


class AitkenRelaxation:
    """Aitken's dynamic relaxation of the staggered fixed point (SNES solve <-> local update):
    x <- x_old + omega (x_new - x_old), with omega from the last two update residuals
    (Irons-Tuck / Kuettler-Wall).  Only owned points enter the dot products, so the
    relaxation is identical on any number of ranks.  The relaxed values are projected back
    to the admissible set (lambda_fm >= 1, d_n <= d < d_cri)."""

    def __init__(self, state, omega0=1.0, omega_max=2.0):
        self.state = state
        self.omega0 = omega0
        self.omega_max = omega_max
        self._r_prev = None
        self.omega = omega0

    def relax(self, before_arrays: dict, pass_no: int) -> None:
        st = self.state
        comm = st.layout.mesh.comm
        old = {}
        new = {}
        for name, f in st.current.items():
            new[name] = f.x.array.copy()
            old[name] = before_arrays[name]
        r = {k: new[k] - old[k] for k in new}
        if pass_no == 1 or self._r_prev is None:
            omega = self.omega0
        else:
            num = den = 0.0
            for k in r:
                n = self._owned_dofs(k)
                dr = r[k][n] - self._r_prev[k][n]
                num += float(np.dot(self._r_prev[k][n], dr))
                den += float(np.dot(dr, dr))
            num = comm.allreduce(num)
            den = comm.allreduce(den)
            omega = -self.omega * num / den if den > 0 else self.omega0
            omega = float(np.clip(omega, 0.1, self.omega_max))
        self.omega = omega
        self._r_prev = r
        for k, f in st.current.items():
            f.x.array[:] = old[k] + omega * r[k]
        if "lam_fm" in st.current:
            a = st.current["lam_fm"].x.array
            np.maximum(a, 1.0, out=a)
        if "d" in st.current:
            a = st.current["d"].x.array
            np.maximum(a, st.committed["d"].x.array, out=a)

    def _owned_dofs(self, name):
        f = self.state.current[name]
        V = f.function_space
        n = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
        return slice(0, n)
