"""A deforming fully periodic cell: homogeneous deformation of a periodic bonded packing.

The cell matrix (3 × 3, m; columns the edge vectors) is H(t) = (I + E(t)) H0, H0 = diag(box
lengths), E(t) a prescribed displacement gradient (E_ab = ∂u_a/∂x_b) whose row a is a
:class:`~tibpm.engine.motion.Motion` profile; E(0) = 0. Simple shear γ(t) in x along y:
``rows = {0: Motion(amplitude=(0, γ0, 0), omega=ω)}``.

- Minimum image in fractional coordinates: s = H⁻¹(x_j − x_i), d = H (s − round(s)); j's image
  moves with j's velocity plus dH/dt m, m = −round(s) (Yade's periodic ``Cell``, ``velGrad``).
- Particles follow the cell (Yade's ``homoDeform``): every free particle gets the affine
  acceleration D_n x, D_n = (F_{n+1} − 2F_n + F_{n−1}) F_n⁻¹/Δt², F_k = I + E(t_k), as a particle
  force (never in the bond sums), so Verlet keeps an affine packing on x = F(t_k) X for any
  profile; from rest, the first half-kick takes 2(F_1 − F_0) F_0⁻¹/Δt².
- Virial stress σ = (1/V) Σ_bonds f_i ⊗ d (Pa, tension positive), V = det H.

The cell is the simulation's space (``Simulation(..., space=DeformingCell(rows))``): its step
beginning writes H(t), H⁻¹, the mid-step dH/dt and D; a deforming space makes the builder take
a path that runs step beginnings (serial or thread pool, atomic adds).
"""


import numpy as np
import taichi as ti

from tibpm.laws.base import held as lv
from tibpm.engine.motion import Motion, MotionFields
from tibpm.engine.space import Space



def _entries(field):
    """The 3 × 3 entries of a 0-d matrix field, read in Taichi scope from plain Python."""
    from taichi.lang import impl

    m = impl.subscript(None, field, None)
    return [[lv(impl.subscript(None, m, a, b)) for b in range(3)] for a in range(3)]


class DeformingCell(Space):
    """rows: ``{a: Motion}``, row a of E(t) (1/1, the displacement profile read as ∂u_a/∂x_b);
    rows not given stay zero. H0 = diag(box lengths) of the system, which must be periodic on
    all three axes."""

    deforms = True

    def __init__(self, rows: dict):
        super().__init__()
        self.rows = {int(a): m for a, m in dict(rows).items()}
        for a, m in self.rows.items():
            if a not in (0, 1, 2):
                raise ValueError(f"cell row {a}: rows of E are 0, 1, 2")
            if not isinstance(m, Motion):
                raise ValueError(f"cell row {a}: expected a Motion, got {type(m).__name__}")
            if m.turns:
                raise ValueError(f"cell row {a}: a row of E may not spin")
            if np.any(m.displacement(0.0) != 0.0):
                raise ValueError(f"cell row {a}: E(0) = {m.displacement(0.0).tolist()}; the "
                                 "deformation must start from E(0) = 0")
        self.tables = any(m.has_table for m in self.rows.values())

    def set_rows(self, rows: dict):
        """A new E(t) (rows as in the constructor), from the next :meth:`Simulation.reset`
        on; a table needs a cell built with one."""
        new = DeformingCell(rows)
        if new.tables and not self.tables:
            raise ValueError("this cell was built without motion tables: pass a table row "
                             "to the constructor")
        self.rows = new.rows
        for a in range(3):
            self.store.write(a, self.rows.get(a, Motion()))

    # ------------------------------------------------------------- host side
    def gradient(self, t: float) -> np.ndarray:
        """E(t) (3, 3) on the host (the kernels evaluate the same profiles)."""
        e = np.zeros((3, 3))
        for a, m in self.rows.items():
            e[a] = m.displacement(t)
        return e

    def matrix(self) -> np.ndarray:
        """The present cell matrix H (3, 3) m, as the kernels last wrote it."""
        return self.h.to_numpy()

    def host_image(self, d: np.ndarray) -> np.ndarray:
        """(B, 3) differences x_j − x_i (m) to their nearest image in the present cell."""
        h = self.matrix()
        s = d @ np.linalg.inv(h).T
        return (s - np.round(s)) @ h.T

    def stress(self, sim) -> np.ndarray:
        """The virial stress (3, 3) Pa of the bonds' present forces, (1/V) Σ f_i ⊗ d."""
        s = sim.system
        x = sim.x.to_numpy()
        d = self.host_image(x[s.bond_j] - x[s.bond_i])
        f = sim.bond_forces()["force"]
        return f.T @ d / abs(np.linalg.det(self.matrix()))

    # ------------------------------------------------------------- space
    def bind(self, system):
        if not np.all(system.periodic):
            raise ValueError(f"DeformingCell: the system must be periodic on x, y, z, got "
                             f"periodic = {np.asarray(system.periodic).tolist()}")
        self.box_size = self.periodic = None
        super().bind(system)
        self.h0 = np.diag(self.box_size)
        self.store = MotionFields(3, self.tables).allocate()
        for a in range(3):
            self.store.write(a, self.rows.get(a, Motion()))
        self.h, self.h_inv, self.h_rate, self.affine = (ti.Matrix.field(3, 3, ti.f64, ())
                                                        for _ in range(4))
        self.h0_field = ti.Matrix.field(3, 3, ti.f64, ())
        self.h0_field[None] = self.h0.tolist()

    def step_begin(self, sim):
        rows = self.store.displacement_func()
        h, h_inv, h_rate, affine, h0 = self.h, self.h_inv, self.h_rate, self.affine, self.h0_field

        @ti.func
        def deformation(t):
            f = ti.Matrix.identity(ti.f64, 3)
            for a in ti.static(range(3)):
                e = rows(a, t)
                for b in ti.static(range(3)):
                    f[a, b] += e[b]
            return f

        @ti.func
        def begin(t_new, dt):
            # from rest: before t = 0 the cell is held at F(0) = I
            f_prev = deformation(ti.max(t_new - dt, 0.0))
            f_now = deformation(t_new)
            f_next = deformation(t_new + dt)
            f_inv = f_now.inverse()
            h[None] = f_now @ h0[None]
            h_inv[None] = h[None].inverse()
            h_rate[None] = (f_now - f_prev) @ h0[None] / dt
            # at t = 0 velocity Verlet opens from v = 0 with a half-kick: twice D_0, so that
            # v(Δt/2) = (F_1 − F_0) X/Δt
            start = ti.select(t_new < 0.5 * dt, 2.0, 1.0)
            affine[None] = start * (f_next - 2.0 * f_now + f_prev) @ f_inv / (dt * dt)

        self._begin = begin
        return begin

    def particle_force(self, sim):
        x, inv_mass, affine = sim.particles.x, sim.particles.inv_mass, self.affine

        @ti.func
        def force(p):
            return affine[None] @ x[p] / inv_mass[p], ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)

        return force

    def reset(self, sim):
        if getattr(self, "_at_start", None) is None:
            begin = self._begin

            @ti.kernel
            def at_start(dt: ti.f64):
                begin(0.0, dt)

            self._at_start = at_start
        self._at_start(sim.dt)

    def record(self, sim) -> dict:
        return {"cell_matrix": (self.matrix(), "m", "cell matrix H = (I + E) H0, columns the "
                                                     "edge vectors"),
                "virial_stress": (self.stress(sim), "Pa", "bond virial stress (1/V) Σ f_i ⊗ d")}

    def describe(self) -> str:
        rows = ", ".join(f"row {a}" for a in sorted(self.rows)) or "none"
        return f"deforming periodic cell H = (I + E(t)) H0 (E rows prescribed: {rows})"

    # ------------------------------------------------------------- bond kinematics
    def image(self, d, box=None):
        """j's nearest image in the present cell (compile time, on Taichi values): the bond
        vector (3 values, m) and the image's extra velocity −dH/dt round(s) (3 values, m/s);
        ``box`` is not read (the cell matrix holds the lengths)."""
        h, h_inv, h_rate = (_entries(f) for f in (self.h, self.h_inv, self.h_rate))
        s = [lv(h_inv[a][0] * d[0] + h_inv[a][1] * d[1] + h_inv[a][2] * d[2]) for a in range(3)]
        m = [lv(ti.round(s[a])) for a in range(3)]
        frac = [lv(s[a] - m[a]) for a in range(3)]
        out = [lv(h[a][0] * frac[0] + h[a][1] * frac[1] + h[a][2] * frac[2]) for a in range(3)]
        v_image = [lv(-(h_rate[a][0] * m[0] + h_rate[a][1] * m[1] + h_rate[a][2] * m[2]))
                   for a in range(3)]
        return out, v_image
