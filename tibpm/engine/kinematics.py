"""The kinematics and forces of one bond, written once.

Plain Python run at compile time inside the kernels: every value is a Taichi scalar (one bond)
or a Taichi W-vector (W bonds side by side, which LLVM's SLP vectoriser packs into SIMD
instructions); a 3-vector is a list of three such values.

Per step of Δt (velocity Verlet: positions at the end of the step, velocities at its middle):
- normal channel: the change of the bond's length, Δe_n = (|d| − L) − e_n^{old};
- tangential channel: the relative velocity of the two surface points at the lever arms
  a_i = |d| r_i/(r_i + r_j), a_j = |d| − a_i, normal part removed, times Δt;
- bending and twisting: the relative angular velocity, split along the bond axis, times Δt.
The vector histories turn with the bond: by the smallest rotation taking last step's axis a to
n, R v = v − (v·n)(a + n)/(1 + a·n), then about n by φ = ½(ω_i + ω_j)·n Δt (PFC's parallel
bond), as the Cayley rotation v' = ((1 − h²) v + 2h n × v)/(1 + h²), h = φ/2 (second order).
They are kept in the co-rotating bond frame (t₁, t₂ = n × t₁, :mod:`tibpm.engine.layout`), so
only t₁ is turned.
Forces: F_i = (A/L) s_n n + α (A/L) s_t on particle i (minus on j), torques a_i n × F_t and
a_j n × F_t from the shear force, bending moment (I/L) s_b and twisting moment α (J/L) s_tw n,
with A = πR_b², I = πR_b⁴/4, J = 2I (geometry per bond: L, R_b, r_i/(r_i + r_j), A/L).
"""

from __future__ import annotations

import taichi as ti

from tibpm.laws.base import held as lv  # every intermediate held in a local variable


def dot(a, b):
    return lv(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])


def cross(a, b):
    return [lv(a[1] * b[2] - a[2] * b[1]), lv(a[2] * b[0] - a[0] * b[2]),
            lv(a[0] * b[1] - a[1] * b[0])]


def axpy(s, a, b):
    """s a + b (s a value or a Python float)."""
    return [lv(s * a[c] + b[c]) for c in range(3)]


def scale(s, a):
    return [lv(s * a[c]) for c in range(3)]


def sub(a, b):
    return [lv(a[c] - b[c]) for c in range(3)]


def reject(a, n):
    """a minus its component along the unit vector n."""
    return axpy(-dot(a, n), n, a)


def inverse_length(dist):
    """1/|d|, and 0 (no force, no NaN) for a bond of zero length: the diagnostics then stop
    the run naming the bond (:mod:`tibpm.engine.diagnostics`)."""
    return lv(ti.select(dist > 0.0, 1.0 / dist, 0.0))


class BondModel:
    """The compile-time description of a bond network's force: the law, the channels on,
    α, the history layout and the space (:class:`tibpm.engine.space.Space`: its minimum image,
    moving with a deforming cell)."""

    def __init__(self, law, layout, alpha: float, tangential: bool, moments: bool, space):
        self.law, self.layout, self.alpha = law, layout, float(alpha)
        self.space = space
        self.tangential, self.moments = bool(tangential), bool(moments)
        self.rotation = self.tangential or self.moments

    def forces(self, xi, xj, vi, vj, wi, wj, hist_in, geom, coef, box, dt):
        """One step of the bonds whose loaded state is given: positions, velocities, spins
        (3 values each), history (H values), geometry (L, R_b, r_i/(r_i + r_j), A/L), the law's
        step coefficients, the box lengths, Δt. Returns (new history, force on i, torque on i,
        torque on j): 3 values each except the history."""
        law, lay = self.law, self.layout
        rest, rb, frac, g_n = geom
        d, v_image = self.space.image(sub(xj, xi), box)
        if v_image is not None:  # j's image in a deforming cell moves with it
            vj = axpy(1.0, v_image, vj)
        hist_out = list(hist_in)
        dist = lv(ti.sqrt(dot(d, d)))
        n = scale(inverse_length(dist), d)
        ext = lv(dist - rest)
        hist_out[0] = ext
        off_n, hpc = lay.normal, lay.hpc
        new, s_n = law.advance(hist_in[off_n:off_n + hpc], ext - hist_in[0], coef)
        hist_out[off_n:off_n + hpc] = new
        if not self.rotation:
            return (hist_out,) + self.assemble(n, g_n, rb, s_n)
        off_ax = lay.axis
        axis_old = hist_in[off_ax:off_ax + 3]
        hist_out[off_ax:off_ax + 3] = n
        # velocities are of mid-step: paired with the mid-step axis (a rigid turn of θ per step
        # is then exact to O(θ³))
        d_mid = axpy(-0.5 * dt, sub(vj, vi), d)
        dist_mid = lv(ti.sqrt(dot(d_mid, d_mid)))
        n_mid = scale(inverse_length(dist_mid), d_mid)
        h = lv(0.25 * dt * dot(axpy(1.0, wi, wj), n_mid))  # half the mean spin angle
        frame = self.turned_frame(hist_in, hist_out, axis_old, n, h)
        s_t = levers = s_b = s_tw = None
        if self.tangential:
            a_i = lv(dist_mid * frac)
            a_j = lv(dist_mid - a_i)
            levers = (a_i, a_j)
            v_rel = sub(axpy(1.0, vj, cross(wj, scale(-a_j, n_mid))),
                        axpy(1.0, vi, cross(wi, scale(a_i, n_mid))))
            du_t = scale(dt, reject(v_rel, n_mid))
            s_t = self.vector_channel(hist_in, hist_out, lay.tangential, frame, du_t, coef)
        if self.moments:
            dw = sub(wj, wi)
            dw_n = dot(dw, n_mid)
            dth_b = scale(dt, axpy(-dw_n, n_mid, dw))
            s_b = self.vector_channel(hist_in, hist_out, lay.bending, frame, dth_b, coef)
            off_tw = lay.twisting
            new, s_tw = law.advance(hist_in[off_tw:off_tw + hpc], dw_n * dt, coef)
            hist_out[off_tw:off_tw + hpc] = new
        return (hist_out,) + self.assemble(n, g_n, rb, s_n, s_t, levers, s_b, s_tw)

    def assemble(self, n, g_n, rb, s_n, s_t=None, levers=None, s_b=None, s_tw=None):
        """Force on i and torques on i and j (3 values each) from the channels' generalised
        stresses: normal s_n, shear s_t (3) with the lever arms (a_i, a_j), bending s_b (3),
        twist s_tw; None for a channel that is off. The one home of the geometry factors
        A/L (g_n), αA/L, I/L = (A/L)R_b²/4 and αJ/L = 2α I/L."""
        force = scale(lv(g_n * s_n), n)
        zero = 0.0 * g_n
        torque_i = torque_j = [zero, zero, zero]
        if s_t is not None:
            f_t = scale(lv(self.alpha * g_n), s_t)
            force = axpy(1.0, f_t, force)
            arm = cross(n, f_t)
            torque_i = scale(levers[0], arm)
            torque_j = scale(levers[1], arm)
        if s_b is not None:
            g_b = lv(g_n * (0.25 * rb * rb))
            m = axpy(lv(self.alpha * 2.0 * g_b * s_tw), n, scale(g_b, s_b))
            torque_i = axpy(1.0, m, torque_i)
            torque_j = sub(torque_j, m)
        return force, torque_i, torque_j

    def turned_frame(self, hist_in, hist_out, axis_old, n, h):
        """The bond frame (t₁, t₂) turned with the bond: last step's t₁ (normal to last step's
        axis ``axis_old``) by the smallest rotation onto the plane normal to ``n``, then about
        ``n`` by 2 atan(h) (h half the mean spin angle); stored into ``hist_out``."""
        off = self.layout.frame
        t_old = hist_in[off:off + 3]
        swung = axpy(lv(-dot(t_old, n) / (1.0 + dot(axis_old, n))), axpy(1.0, axis_old, n), t_old)
        spun = axpy(lv(2.0 * h), cross(n, swung), scale(lv(1.0 - h * h), swung))
        t1 = scale(lv(1.0 / (1.0 + h * h)), spun)
        hist_out[off:off + 3] = t1
        return t1, cross(n, t1)

    def vector_channel(self, hist_in, hist_out, off, frame, de, coef):
        """A vector channel's history (slots off + 2 h + c: component c along frame vector
        t_c of history slot h) advanced by the increment ``de`` (3 values, lab frame; its part
        along the axis is dropped); returns the channel's stress (3 values, lab frame)."""
        t1, t2 = frame
        de_frame = (dot(de, t1), dot(de, t2))
        s, hpc = [], self.layout.hpc
        for c in range(2):
            new, s_c = self.law.advance([hist_in[off + 2 * h + c] for h in range(hpc)],
                                        de_frame[c], coef)
            for h in range(hpc):
                hist_out[off + 2 * h + c] = new[h]
            s.append(s_c)
        return axpy(s[1], t2, scale(s[0], t1))

    def stress_readout(self, hist_in, geom, n):
        """Force on i, torque on i, torque on j held by a bond's history (no update): the
        bond's present force for records (3 values each; the lever arms at the present
        length). ``n`` the present axis."""
        law, lay = self.law, self.layout
        rest, rb, frac, g_n = geom
        hpc = lay.hpc

        off_fr = lay.frame
        t1 = hist_in[off_fr:off_fr + 3] if self.rotation else None
        t2 = cross(n, t1) if self.rotation else None

        def vector(off):
            s1, s2 = [law.stress_of([hist_in[off + 2 * h + c] for h in range(hpc)])
                      for c in range(2)]
            return axpy(s2, t2, scale(s1, t1))

        s_n = law.stress_of(hist_in[lay.normal:lay.normal + hpc])
        s_t = levers = s_b = s_tw = None
        if self.tangential:
            dist = lv(rest + hist_in[0])
            levers = (lv(dist * frac), lv(dist - dist * frac))
            s_t = vector(lay.tangential)
        if self.moments:
            s_b = vector(lay.bending)
            s_tw = law.stress_of(hist_in[lay.twisting:lay.twisting + hpc])
        force, torque_i, torque_j = self.assemble(n, g_n, rb, s_n, s_t, levers, s_b, s_tw)
        return {"normal": lv(g_n * s_n), "force": force, "torque_i": torque_i,
                "torque_j": torque_j}
