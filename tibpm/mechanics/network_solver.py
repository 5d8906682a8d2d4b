"""Linear (small-strain) stiffness of a bonded particle network, numpy/scipy only: the oracle
the Taichi engine is checked against.

Every particle p has 6 unknowns, q = (u_p (3) m, θ_p (3) rad), stored as q[6p:6p+3] and
q[6p+3:6p+6]. A bond i–j with rest vector d = x_j − x_i (minimum image on periodic axes),
length L, axis n = d/L, bond radius R_b, area A = πR_b², lever arms a_i = L r_i/(r_i + r_j),
a_j = L − a_i is linearised exactly as ``tibpm.engine`` moves it:

- relative displacement of the bond's contact point, δ = u_j − u_i + n × (a_i θ_i + a_j θ_j)
  (the engine's v_rel = v_j + ω_j × (−a_j n) − v_i − ω_i × (a_i n), times Δt);
- force on i, f_i = k (A/L) [(n·δ) n + α (δ − (n·δ) n)]: normal stiffness kA/L, tangential αkA/L;
- with ``moments``: relative rotation δθ = θ_j − θ_i, moment on i k (I/L)[(δθ)_⊥ + 2α (n·δθ) n]
  with I = πR_b⁴/4 (bending I, twisting J = 2I, times α).

So the bond energy is ½ δᵀ D δ + ½ δθᵀ D_θ δθ, D = k(A/L)(nnᵀ + α(1 − nnᵀ)), and the network's
stiffness K = Σ_b B_bᵀ D_b B_b (6N × 6N, sparse) per unit law modulus k = 1 Pa. By the
correspondence principle a viscoelastic law (same τ_i on every channel) gives K·G*_law(ω).

A homogeneous macroscopic displacement gradient E (3 × 3, E_ab = ∂u_a/∂x_b) adds E d to δ on every
bond (the affine part; the fluctuations q are periodic), which is how :func:`homogenise` finds
the bulk elastic tensor of a fully periodic packing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["BondOperators", "bond_operators", "volumetric_operators", "nodal_volume_operators",
           "homogenise", "BulkFactors", "bulk_factors",
           "slab_response", "SlabResponse", "walled_response", "WalledResponse"]

#: Voigt order of the symmetric strains and stresses: xx, yy, zz, yz, xz, xy
VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def _skew(n: np.ndarray) -> np.ndarray:
    """(B, 3, 3) matrices S with S v = n × v for each row of n (B, 3)."""
    s = np.zeros(n.shape[:-1] + (3, 3))
    s[..., 0, 1], s[..., 0, 2] = -n[..., 2], n[..., 1]
    s[..., 1, 0], s[..., 1, 2] = n[..., 2], -n[..., 0]
    s[..., 2, 0], s[..., 2, 1] = -n[..., 1], n[..., 0]
    return s


@dataclass
class BondOperators:
    """The network's linear operators per unit law modulus (k = 1 Pa).

    stiffness: K (6N, 6N) sparse, N/m (translations) and N·m/rad (rotations) blocks;
    strain_coupling: G (6N, 9), the force on q from a unit entry of E (row-major E_ab);
    affine: H (9, 9), the energy matrix of the affine part; branch: d (B, 3) m.
    """

    stiffness: sp.csr_matrix
    strain_coupling: np.ndarray
    affine: np.ndarray
    branch: np.ndarray


def _bond_vectors(system) -> np.ndarray:
    from tibpm.sample.periodic_image import bond_vectors

    return bond_vectors(system)


def volumetric_operators(system, bulk_ratio: float, volumes=None,
                         weights: str = "lps") -> BondOperators:
    """K, G, H of the volumetric term (:mod:`tibpm.mechanics.bond_dilatation`) of bulk modulus
    ``bulk_ratio`` × k, per unit law modulus k: its energy Σ ½ K V_i θ_i² with the linearised
    dilatation θ_i = Σ_b c_ib n_b·(u_j − u_i + E d_b) (translations only)."""
    from tibpm.mechanics import bond_dilatation as volumetric

    nbh = volumetric.neighbourhood(system, volumes, weights)
    i, j = system.bond_i, system.bond_j
    nb, npart = len(i), system.n_particles
    d = _bond_vectors(system)
    n = d / np.linalg.norm(d, axis=1)[:, None]
    # θ = T q + A e: rows particles, columns the 6N dofs (translations) and the 9 entries of E
    rows = np.concatenate([np.repeat(i, 6), np.repeat(j, 6)])
    dofs = np.concatenate([6 * i[:, None] + np.arange(3), 6 * j[:, None] + np.arange(3)], 1)
    cols = np.concatenate([dofs, dofs]).ravel()
    vals = np.concatenate([np.concatenate([-nbh.c_i[:, None] * n, nbh.c_i[:, None] * n], 1),
                           np.concatenate([-nbh.c_j[:, None] * n, nbh.c_j[:, None] * n], 1)])
    t_op = sp.csr_matrix((vals.ravel(), (rows, cols)), shape=(npart, 6 * npart))
    nd = (n[:, :, None] * d[:, None, :]).reshape(nb, 9)          # n_a d_c at E_ac
    a_op = (np.einsum("b,bm->bm", nbh.c_i, nd), np.einsum("b,bm->bm", nbh.c_j, nd))
    affine_theta = np.zeros((npart, 9))
    np.add.at(affine_theta, i, a_op[0])
    np.add.at(affine_theta, j, a_op[1])
    w = sp.diags(float(bulk_ratio) * nbh.volume)
    stiffness = (t_op.T @ w @ t_op).tocsr()
    coupling = np.asarray(t_op.T @ (w @ affine_theta))
    affine = affine_theta.T @ (w @ affine_theta)
    return BondOperators(stiffness, coupling, affine, d)


def nodal_volume_operators(system, bulk_ratio: float) -> BondOperators:
    """K, G, H of the nodal-volume term (:mod:`tibpm.mechanics.node_volumes`) of bulk modulus
    ``bulk_ratio`` × k, per unit law modulus k: energy Σ ½ K v0_i (J_i − 1)², J_i − 1 linear in
    the translations and equal to tr E for an affine E at every node."""
    from tibpm.mechanics import node_volumes as nodal_volume

    tets = nodal_volume.tetrahedra(system)
    op3 = nodal_volume.dilatation_operator(system, tets).tocoo()
    npart = system.n_particles
    cols = 6 * (op3.col // 3) + op3.col % 3
    t_op = sp.csr_matrix((op3.data, (op3.row, cols)), shape=(npart, 6 * npart))
    affine_theta = np.tile(np.eye(3).ravel(), (npart, 1))
    w = sp.diags(float(bulk_ratio) * tets.node_volume0)
    return BondOperators((t_op.T @ w @ t_op).tocsr(), np.asarray(t_op.T @ (w @ affine_theta)),
                         affine_theta.T @ (w @ affine_theta), _bond_vectors(system))


def _with_volumetric(ops: BondOperators, system, bulk_ratio: float,
                     weights: str = "lps") -> BondOperators:
    """``weights``: "lps" or "exact" (the bond-based term), "nodal" (the nodal-volume term)."""
    if not bulk_ratio:
        return ops
    vol = (nodal_volume_operators(system, bulk_ratio) if weights == "nodal"
           else volumetric_operators(system, bulk_ratio, weights=weights))
    return BondOperators(ops.stiffness + vol.stiffness, ops.strain_coupling + vol.strain_coupling,
                         ops.affine + vol.affine, ops.branch)


def bond_operators(system, alpha: float = 1.0, tangential: bool = True,
                   moments: bool = False) -> BondOperators:
    """K, G, H of ``system`` (a :class:`tibpm.sample.system.BondedSystem`) per unit law modulus, with
    the tangential factor α and the same channel switches as ``tibpm.engine.Simulation``."""
    if alpha < 0:
        raise ValueError(f"alpha = {alpha}: expected α ≥ 0")
    i, j = system.bond_i, system.bond_j
    nb, npart = len(i), system.n_particles
    d = _bond_vectors(system)
    length = np.linalg.norm(d, axis=1)
    n = d / length[:, None]
    area = np.pi * system.bond_radius ** 2
    g_n = area / length                                          # m (A/L)
    frac = system.radius[i] / (system.radius[i] + system.radius[j])
    a_i, a_j = length * frac, length * (1 - frac)
    nn = n[:, :, None] * n[:, None, :]
    eye = np.eye(3)[None]
    alpha_t = alpha if tangential else 0.0
    dmat = g_n[:, None, None] * (nn + alpha_t * (eye - nn))      # (B, 3, 3) N/m per Pa
    s = _skew(n)
    # δ = B_b [u_i, θ_i, u_j, θ_j]: blocks −1, a_i S, +1, a_j S
    blocks = np.concatenate([-np.broadcast_to(eye, (nb, 3, 3)), a_i[:, None, None] * s,
                             np.broadcast_to(eye, (nb, 3, 3)), a_j[:, None, None] * s], axis=2)
    k_loc = np.einsum("bki,bkl,blj->bij", blocks, dmat, blocks)  # (B, 12, 12)
    if moments:
        g_b = g_n * 0.25 * system.bond_radius ** 2               # I/L, m³
        dth = g_b[:, None, None] * ((eye - nn) + 2 * alpha * nn)
        rot = np.zeros((nb, 3, 12))
        rot[:, :, 3:6], rot[:, :, 9:12] = -eye, eye
        k_loc += np.einsum("bki,bkl,blj->bij", rot, dth, rot)
    dofs = np.concatenate([6 * i[:, None] + np.arange(6), 6 * j[:, None] + np.arange(6)], 1)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    stiffness = sp.csr_matrix((k_loc.ravel(), (rows, cols)), shape=(6 * npart, 6 * npart))
    # affine part: δ += E d = C_b e, C_b[a, 3a + c] = d_c
    c_b = np.zeros((nb, 3, 9))
    for a in range(3):
        c_b[:, a, 3 * a:3 * a + 3] = d
    dc = np.einsum("bkl,blm->bkm", dmat, c_b)                    # (B, 3, 9)
    coupling_loc = np.einsum("bki,bkm->bim", blocks, dc)         # (B, 12, 9)
    coupling = np.zeros((6 * npart, 9))
    np.add.at(coupling, dofs.ravel(), coupling_loc.reshape(-1, 9))
    affine = np.einsum("bkm,bkl->ml", c_b, dc)
    return BondOperators(stiffness, coupling, affine, d)


def _solve_psd(k: sp.spmatrix, rhs: np.ndarray, rhs_scale: float = 0.0,
               tol: float = 1e-13) -> np.ndarray:
    """Solution of K x = rhs (rhs (n,) or (n, m)) for a positive semi-definite K whose null
    space (rigid translations, free spins, the cubic lattice's counter-rotating "gear" spins)
    rhs does not load: conjugate gradients on the Jacobi-scaled system D^−½ K D^−½ (D = diag K,
    translations and rotations differ by L²) from x = 0, whose Krylov space stays off the null
    space, so the unloaded zero modes stay at round-off. Dofs no bond touches (diag 0: α = 0
    spins, rattlers) stay 0. The backward error ‖b − Kx‖/(max(‖b‖, rhs_scale) +
    max diag K ‖x‖) is checked (rhs_scale: a typical load, for an rhs that is itself
    round-off)."""
    rhs = np.asarray(rhs, float)
    diag = k.diagonal()
    active = diag > 1e-14 * float(np.max(diag, initial=0.0))
    inv_sqrt = np.zeros_like(diag)
    inv_sqrt[active] = 1.0 / np.sqrt(diag[active])
    ka = k[active][:, active]
    scaled = (sp.diags(inv_sqrt[active]) @ ka @ sp.diags(inv_sqrt[active])).tocsr()
    cols = rhs.reshape(len(diag), -1)
    x = np.zeros_like(cols)
    # absolute floor: a column that is round-off next to the typical load is solved to that
    b_all = cols[active] * inv_sqrt[active, None]
    floor = tol * max(np.linalg.norm(b_all, axis=0).max(initial=0.0),
                      rhs_scale / np.sqrt(float(np.max(diag, initial=1.0))))
    for c in range(cols.shape[1]):
        b = b_all[:, c]
        if np.linalg.norm(b) <= floor:
            continue
        y, info = spla.cg(scaled, b, rtol=tol, atol=floor, maxiter=20 * len(b))
        if info != 0:
            raise RuntimeError(f"bond network solve: conjugate gradients did not converge "
                               f"({info} iterations; is the packing connected and rigid?)")
        x[active, c] = y * inv_sqrt[active]
    scale = max(np.linalg.norm(cols), rhs_scale) + float(np.max(diag)) * np.linalg.norm(x)
    res = np.linalg.norm(cols - k @ x) / max(scale, 1e-300)
    if res > 1e-11:
        raise RuntimeError(f"bond network solve: backward error {res:.3g} > 1e-11 "
                           "(a load on a zero-stiffness mode: is the packing connected?)")
    return x.reshape(rhs.shape)


def homogenise(system, alpha: float = 1.0, tangential: bool = True,
               moments: bool = False, bulk_ratio: float = 0.0,
               volumetric_weights: str = "lps") -> np.ndarray:
    """Bulk elastic tensor per unit law modulus of a fully periodic ``system``: (6, 6) Voigt
    matrix C (dimensionless: Pa of stress per Pa of k per unit strain; shear columns for
    engineering strains 2ε_ab), from the energy minimised over the non-affine displacements and
    the rotations under each unit macroscopic strain, C = (H − Gᵀ K⁻¹ G)/V. ``bulk_ratio``:
    a volumetric term of bulk modulus ``bulk_ratio`` × k joins the bonds
    (:func:`volumetric_operators`)."""
    if not np.all(system.periodic):
        raise ValueError(f"periodic = {list(system.periodic)}: homogenise needs a fully "
                         "periodic packing")
    ops = _with_volumetric(bond_operators(system, alpha, tangential, moments), system,
                           bulk_ratio, volumetric_weights)
    t = np.zeros((9, 6))                                        # E (row-major) of unit Voigt strains
    for col, (a, b) in enumerate(VOIGT):
        if a == b:
            t[3 * a + b, col] = 1.0
        else:
            t[3 * a + b, col] = t[3 * b + a, col] = 0.5
    g = ops.strain_coupling @ t
    # a typical load: the largest dof stiffness times the affine displacements of a unit strain
    load = float(np.max(ops.stiffness.diagonal())) * float(np.linalg.norm(ops.branch))
    q = _solve_psd(ops.stiffness, -g, rhs_scale=load)
    volume = float(np.prod(system.box_size))
    return (t.T @ ops.affine @ t + g.T @ q) / volume


@dataclass
class BulkFactors:
    """Bulk micro–macro factors per unit law modulus (macroscopic modulus / bond law modulus k).

    shear_factor: mean of C44, C55, C66 (simple shear along the box axes, as the rheometer
    shears); isotropic_shear_factor: the Voigt-type isotropic projection
    (C11+C22+C33 − C12−C13−C23 + 3(C44+C55+C66))/15; bulk_factor K = Σ_{a,b≤3} C_ab/9;
    uniaxial_strain_factor: mean of C11, C22, C33; poisson_ratio: C12/(C11 + C12) with the means
    of the diagonal and off-diagonal normal entries (uniaxial stress along a box axis);
    coordination: mean bonds per particle; stiffness: the (6, 6) Voigt matrix.
    """

    shear_factor: float
    isotropic_shear_factor: float
    bulk_factor: float
    uniaxial_strain_factor: float
    poisson_ratio: float
    coordination: float
    stiffness: np.ndarray


def bulk_factors(system, alpha: float = 1.0, tangential: bool = True,
                 moments: bool = False, bulk_ratio: float = 0.0,
                 volumetric_weights: str = "lps") -> BulkFactors:
    """:class:`BulkFactors` of a fully periodic ``system`` (see :func:`homogenise`), with a
    volumetric term of bulk modulus ``bulk_ratio`` × k when given."""
    c = homogenise(system, alpha, tangential, moments, bulk_ratio, volumetric_weights)
    c11 = float(np.mean(np.diag(c)[:3]))
    c12 = float(np.mean([c[0, 1], c[0, 2], c[1, 2]]))
    c44 = float(np.mean(np.diag(c)[3:]))
    iso_g = (3 * c11 - 3 * c12 + 3 * 3 * c44) / 15
    return BulkFactors(shear_factor=c44, isotropic_shear_factor=float(iso_g),
                       bulk_factor=float(c[:3, :3].sum() / 9), uniaxial_strain_factor=c11,
                       poisson_ratio=c12 / (c11 + c12), coordination=float(
                           np.mean(system.coordination())), stiffness=c)


@dataclass
class SlabResponse:
    """Linear response of a slab between a fixed bottom group and a top group displaced by U
    along ``axis``, both with their rotations held.

    modulus: σ_top/(U/H) per unit law modulus (the slab β when static; complex and
    frequency-dependent with masses); mode: (N, 6) displacements/rotations per unit U (m/m and
    rad/m) of the free particles (plates: the prescribed values); mode_mass: Σ m u² + I θ²
    of the static mode per U² (kg), the leading-order inertia of the slab.
    """

    modulus: complex
    mode: np.ndarray
    mode_mass: float


def slab_response(system, bottom_group: int, top_group: int, axis: int, h: float, area: float,
                  alpha: float = 1.0, tangential: bool = True, moments: bool = False,
                  law_modulus: complex = 1.0, omega: float = 0.0, mass=None, inertia=None,
                  ops: BondOperators | None = None) -> SlabResponse:
    """The slab's apparent modulus σ_top/(U/H) (Pa, or per unit law modulus with the default
    ``law_modulus`` = 1) at angular frequency ``omega`` (rad/s; 0: static) for a top group
    displaced by U e_axis, bottom fixed, plate rotations held (as the rheometer scene moves
    them). law_modulus: G*_law(ω) in Pa (multiplies every bond stiffness: correspondence).
    mass, inertia: (N,) kg, kg·m² (default: the system's); h: plate distance (m); area: plate
    area (m²). σ_top is the bond force on the top group along the axis over the area, with
    the sign of ``tibpm.scenes.oscillatory_shear`` (−F_top/A)."""
    ops = ops or bond_operators(system, alpha, tangential, moments)
    npart = system.n_particles
    mass = system.mass if mass is None else np.asarray(mass, float)
    inertia = system.inertia if inertia is None else np.asarray(inertia, float)
    group = system.group
    prescribed = np.repeat((group == bottom_group) | (group == top_group), 6)
    q_p = np.zeros(6 * npart)
    q_p[6 * np.flatnonzero(group == top_group) + axis] = 1.0     # U = 1 m
    m_diag = np.empty(6 * npart)
    m_diag.reshape(npart, 6)[:, :3] = mass[:, None]
    m_diag.reshape(npart, 6)[:, 3:] = inertia[:, None]
    k = ops.stiffness
    free = ~prescribed
    k_ff = k[free][:, free]
    rhs = -(k[free][:, prescribed] @ q_p[prescribed])
    q = q_p.copy()
    q_static = _solve_psd(k_ff, rhs)
    q[free] = q_static
    mode_mass = float(np.sum(m_diag[free] * q_static ** 2))
    if omega:
        dyn = (law_modulus * k_ff - omega ** 2 * sp.diags(m_diag[free])).tocsc()
        q = q.astype(complex)
        q[free] = spla.spsolve(dyn, law_modulus * rhs)
        force = law_modulus * (k @ q)
    else:
        force = law_modulus * (k @ q)
    # K q is minus the bond force on each dof; −F_top/A with F_top the bond force
    top_dofs = 6 * np.flatnonzero(group == top_group) + axis
    sigma = force[top_dofs].sum() / area
    return SlabResponse(complex(sigma * h) if omega else float(np.real(sigma * h)),
                        q.reshape(npart, 6), mode_mass)


@dataclass
class WalledResponse:
    """Static uniaxial-strain response of a packing between rigid frictionless walls.

    modulus: σ/ε per unit law modulus (the plate stress over the plate strain u/H_bond when the
    load axis is walled, the mean stress σ_aa of the periodic cell over its strain otherwise);
    contact_particle, contact_wall: (C,) the particle and wall (2a: the lower, 2a + 1 the
    upper wall of axis a) of each contact, held to the end; contact_force: (C,) the wall's
    normal force on it per unit ε and law modulus (N/Pa, positive: the wall pushes);
    released: contacts let go because they pulled; side_force: Σ of the contact forces of
    the walls across the load axis (N/Pa); mode: (N, 6) the solution (u m, θ rad) per unit ε.
    """

    modulus: float
    contact_particle: np.ndarray
    contact_wall: np.ndarray
    contact_force: np.ndarray
    released: int
    side_force: float
    mode: np.ndarray


def walled_response(system, walled_axes, lo, hi, load_axis: int = 2, alpha: float = 1.0,
                    tangential: bool = True, moments: bool = False,
                    touch_tol: float = 1e-6) -> WalledResponse:
    """Static response of ``system`` to uniaxial strain ε along ``load_axis`` between rigid
    frictionless planar walls at ``lo[a]`` and ``hi[a]`` (m) of each axis a in ``walled_axes``
    (the other axes periodic in ``system``), as the frictionless cup holds it: a particle whose
    surface lies within ``touch_tol`` × its radius of a wall keeps its centre's normal
    displacement at the wall's (0, or −ε H_bond for the upper wall of a walled load axis,
    H_bond = the centres' extent along it: the cup's plate strain); tangential displacements
    and rotations are free (no friction). A periodic load axis takes ε through the cell's
    affine strain. Contacts that pull (a wall cannot) are released and the solve repeated
    (unilateral walls at zero initial gap). Compression is positive; lo, hi (3,) m."""
    walled = sorted(set(int(a) for a in walled_axes))
    for a in range(3):
        if (a in walled) == bool(system.periodic[a]):
            raise ValueError(f"axis {a}: walled_axes = {walled} with periodic = "
                             f"{list(system.periodic)}; each axis is walled or periodic")
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ops = bond_operators(system, alpha, tangential, moments)
    x, r = system.position, system.radius
    npart = system.n_particles
    parts, walls = [], []
    for a in walled:
        for side, gap in ((0, x[:, a] - r - lo[a]), (1, hi[a] - x[:, a] - r)):
            p = np.flatnonzero(gap <= touch_tol * r)
            parts.append(p)
            walls.append(np.full(len(p), 2 * a + side))
    parts, walls = np.concatenate(parts), np.concatenate(walls)
    la = load_axis
    walled_load = la in walled
    if walled_load:
        h_ref = float(x[:, la].max() - x[:, la].min())    # H_bond: ε = u_plate/H_bond
        strain_aff = h_ref / float(hi[la] - lo[la])     # the walls' strain per unit ε
        origin = lo[la]
    else:
        h_ref, strain_aff, origin = float(system.box_size[la]), 1.0, 0.0
    e = np.zeros(9)
    e[4 * la] = -strain_aff                  # E_aa of compression, per unit ε
    u_aff = -strain_aff * (x[:, la] - origin)
    ge = ops.strain_coupling @ e
    k = ops.stiffness
    axis, upper = walls // 2, walls % 2
    dof = 6 * parts + axis
    target = np.where((axis == la) & (upper == 1), -h_ref, 0.0) - np.where(axis == la,
                                                                           u_aff[parts], 0.0)
    sign = np.where(upper == 1, -1.0, 1.0)
    active = np.ones(len(parts), bool)
    load = float(np.max(k.diagonal())) * float(np.linalg.norm(ops.branch))
    while True:
        fixed = np.zeros(6 * npart, bool)
        q = np.zeros(6 * npart)
        fixed[dof[active]] = True
        q[dof[active]] = target[active]
        free = ~fixed
        q[free] = _solve_psd(k[free][:, free], -(ge[free] + k[free][:, fixed] @ q[fixed]),
                             rhs_scale=load)
        grad = k @ q + ge                    # the walls' force on each dof
        force = np.where(active, sign * grad[dof], 0.0)
        pulling = active & (force < -1e-9 * np.abs(force).max(initial=0.0))
        if not pulling.any():
            break
        active &= ~pulling
    energy = 0.5 * q @ (k @ q) + q @ ge + 0.5 * e @ ops.affine @ e
    area = float(np.prod([system.box_size[a] if system.periodic[a] else hi[a] - lo[a]
                          for a in range(3) if a != la]))
    # the work ½ σ ε × area × H_ref (H_bond, or the periodic cell's length) at unit ε
    modulus = 2.0 * energy / (area * h_ref)
    mode = q.reshape(npart, 6).copy()
    mode[:, la] += u_aff
    keep = active
    return WalledResponse(float(modulus), parts[keep], walls[keep], force[keep],
                          int((~active).sum()), float(force[keep & (axis != la)].sum()), mode)
