"""The nodal-volume term with a viscoelastic bulk law: the node pressure p_i follows a law of
the registry (:mod:`tibpm.laws`) driven by the node's dilatation θ_i = J_i − 1, instead of
the elastic p_i = K θ_i of :class:`~tibpm.engine.terms.nodal_volume.NodalVolume`.

The law acts on one channel per particle, in material units: generalised strain θ (1),
stress p (Pa), so its moduli are bulk moduli (Pa) and its viscosities bulk viscosities
(Pa·s); p(t) = ∫ K(t − s) θ̇(s) ds with K(t) the law's relaxation modulus. Each step, after
the node volumes: Δθ_i = θ_i − θ_i(previous step), the law's update of particle i's
history by Δθ_i (the same exact-exponential or trapezoidal update as a bond channel), then
p̄_t, the mean over a tetrahedron's four nodes, and the forces −p̄_t ∂V_t/∂x_a as in the
elastic term. With the law ``elastic`` of modulus K this is the elastic term (to rounding).
The work is no longer a potential's: the arms dissipate.

Stable step: the law's glassy modulus (its flip-mode spring at Δt → 0, the largest an
explicit step can see: :func:`tibpm.laws.base.flip_stiffness`) takes K's place in the
elastic term's power iteration, so the estimate is conservative for every Δt. A law with a
free dashpot in parallel (``kelvin_voigt``) is refused: its stable step needs the damping
term of :func:`tibpm.mechanics.stable_dt.critical_time_step`, which this term does not give.
"""

from __future__ import annotations

import numpy as np
import taichi as ti

from tibpm.engine.terms.nodal_volume import NodalVolume


class NodalVolumeLaw(NodalVolume):
    """bulk_law: a :class:`tibpm.laws.BondLaw` whose moduli are bulk moduli (Pa)."""

    name = "nodal_volume_law"

    def __init__(self, bulk_law):
        dashpot = bulk_law.free_dashpot()
        if dashpot > 0.0:
            raise ValueError(f"nodal_volume bulk law {bulk_law.name!r}: a free dashpot "
                             f"({dashpot:g} Pa·s) in parallel has no stable-step estimate "
                             "here; use a generalized Maxwell or Burgers law")
        # the glassy modulus: the stable step's K
        super().__init__(float(bulk_law.stability_terms(0.0)[0]))
        self.bulk_law = bulk_law

    def allocate(self, sim):
        super().allocate(sim)
        n, law = sim.system.n_particles, self.bulk_law
        self.hist = ti.field(ti.f64, (n, law.history_per_channel))
        self.law_coef = ti.field(ti.f64, len(law.coefficients(1.0)))   # filled per Δt
        self.theta = ti.field(ti.f64, n)      # θ_i of the last update
        self.pressure = ti.field(ti.f64, n)   # p_i (Pa)
        self._coef_dt = None
        self._update, _ = law.make_channel_funcs(self.hist, self.law_coef)

    def before_launch(self, sim, n: int) -> int:
        """The law's step coefficients for the present Δt (refilled when Δt changes)."""
        if self._coef_dt != sim.dt:
            self.law_coef.from_numpy(np.asarray(self.bulk_law.coefficients(sim.dt), float))
            self._coef_dt = sim.dt
        return n

    def step_begin(self, sim):
        node_volumes = super().step_begin(sim)
        v, v0, theta, pressure, update = self.v, self.v0, self.theta, self.pressure, self._update
        n = sim.system.n_particles

        @ti.func
        def node_pressures(t_new, dt):
            node_volumes(t_new, dt)
            for p in range(n):
                th = v[p] / v0[p] - 1.0
                pressure[p] = update(p, 0, 1, th - theta[p])
                theta[p] = th

        return node_pressures

    def _pressure(self):
        pressure, nodes = self.pressure, self.nodes

        @ti.func
        def mean_pressure(t):
            s = 0.0
            for m in ti.static(range(4)):
                s += pressure[nodes[t][m]]
            return 0.25 * s

        return mean_pressure

    def reset(self, sim):
        for f in (self.hist, self.theta, self.pressure):
            f.fill(0.0)

    def record(self, sim) -> dict:
        out = super().record(sim)
        out["node_pressure"] = (self.pressure.to_numpy(), "Pa",
                                "node pressure p of the nodal-volume term's bulk law")
        return out

    def describe(self) -> str:
        return (f"nodal_volume: bulk law {self.bulk_law.describe()} (glassy K = "
                f"{self.bulk_modulus:g} Pa) on {self._where()} node volumes")
