"""Is a bonded network rigid? Checks made before a run (numpy/scipy).

- Coordination z (bonds per particle) against the isostatic count z_iso = 2·f/c: f degrees of
  freedom per particle, c constraints per bond (normal only: f = 3, c = 1, z_iso = 6; with
  tangential forces, rotations join: f = 6, c = 3, z_iso = 4; with moments c = 6, z_iso = 2).
  Below z_iso a generic network has floppy modes; just above it, modes of very low frequency.
- Rattlers: free particles held by fewer bonds than it takes to pin them (3 bonds without
  moments: three contact points fix a sphere; 1 with moments), found by pruning them
  repeatedly (a particle held only by rattlers is one itself); prescribed particles are
  anchors and never rattlers.
- Loose clusters: connected parts of the bond graph with no prescribed particle (given
  prescribed groups) or, without any, every part but the largest.
- The lowest eigenfrequency ω_min (rad/s) of M⁻¹K per unit law modulus (K: the bond
  stiffness of :func:`tibpm.mechanics.network_solver.bond_operators`, the rotations relaxed:
  M holds the masses only, so a particle spinning alone is no floppy mode); prescribed
  particles are held, and with none one particle is pinned (a periodic cell's rigid
  translation). ω_min below 1e-4 × the highest eigenfrequency is a floppy network (a zero
  mode comes out near 1e-6 × it: the rotations carry 1e-12 of their stiffness as a floor).
- A free body (an open sample with nothing prescribed: the cup scenes, free vibration) has
  zero modes by construction (its rigid rotations about the pinned particle, the mechanisms of
  its free surface: an open cubic lattice with tangential bonds shows ω_min/ω_max ≈ 4e-8), so
  its eigenfrequencies are not computed; it is floppy when its coordination, over all its
  particles, is below z_iso or when bonded clusters are joined to nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

from tibpm.mechanics.content_memo import ContentMemo, content_key

#: ω_min/ω_max below which the network counts as floppy (a zero mode at round-off)
FLOPPY_FREQUENCY_RATIO = 1.0e-4


def isostatic_coordination(tangential: bool = True, moments: bool = False) -> float:
    """z_iso = 2 f / c (see the module docstring)."""
    if moments:
        return 2.0
    return 4.0 if tangential else 6.0


def bonds_to_hold(tangential: bool = True, moments: bool = False) -> int:
    """Bonds a particle needs to be held by (with fixed neighbours)."""
    return 1 if moments else 3


def rattlers(system, prescribed: np.ndarray, need: int) -> np.ndarray:
    """(N,) bool: free particles left with fewer than ``need`` bonds to held particles once
    rattlers are pruned repeatedly (``prescribed`` (N,) bool: anchors, never rattlers)."""
    i, j = system.bond_i, system.bond_j
    n = system.n_particles
    removed = np.zeros(n, bool)
    while True:
        live = ~removed[i] & ~removed[j]
        count = np.bincount(np.concatenate([i[live], j[live]]), minlength=n)
        new = ~removed & ~prescribed & (count < need)
        if not new.any():
            return removed
        removed |= new


def loose_clusters(system, prescribed: np.ndarray,
                   rattled: np.ndarray | None = None) -> tuple[int, np.ndarray]:
    """(clusters, (N,) bool of their particles): parts of the bond graph (the bonds of
    ``rattled`` particles left out, those particles not counted) with no prescribed particle,
    or, without any prescribed particle, every part but the largest."""
    rattled = np.zeros(system.n_particles, bool) if rattled is None else rattled
    label = _components(backbone_bonds(system, ~rattled))
    n_parts = int(label.max()) + 1 if len(label) else 0
    sizes = np.bincount(label[~rattled], minlength=n_parts)
    if prescribed.any():
        held = np.zeros(n_parts, bool)
        held[np.unique(label[prescribed])] = True
    else:
        held = np.zeros(n_parts, bool)
        held[np.argmax(sizes)] = True
    held |= sizes == 0                       # a rattler alone is no cluster
    return int((~held).sum()), ~held[label] & ~rattled


def backbone_bonds(system, keep: np.ndarray):
    """``system`` with only the bonds between particles of ``keep`` (N,) bool."""
    import dataclasses

    bond = keep[system.bond_i] & keep[system.bond_j]
    return dataclasses.replace(system, bond_i=system.bond_i[bond], bond_j=system.bond_j[bond],
                               rest_length=system.rest_length[bond],
                               bond_radius=system.bond_radius[bond])


def eigenfrequency_range(system, prescribed: np.ndarray, *, alpha: float = 1.0,
                         tangential: bool = True, moments: bool = False,
                         law_modulus: float = 1.0) -> tuple[float, float]:
    """(ω_min, ω_max) in rad/s of the network with every bond of modulus ``law_modulus`` (Pa),
    rotations relaxed (see the module docstring), the prescribed particles held (none: one
    pinned). ω_min by shift-invert Lanczos just below zero, ω_max by Lanczos."""
    from tibpm.mechanics.network_solver import bond_operators

    n = system.n_particles
    held = prescribed.copy()
    if not held.any():
        held[0] = True
    k = bond_operators(system, alpha, tangential, moments).stiffness * float(law_modulus)
    dofs = np.arange(6 * n).reshape(n, 6)
    free = dofs[~held].ravel()
    k_ff = k[free][:, free].tocsc()
    is_trans = (free % 6) < 3
    mass = np.where(is_trans, np.repeat(system.mass[~held], 6), 0.0)
    m_op = sp.diags(mass).tocsc()
    if len(free) == 0:
        return float("inf"), float("inf")
    diag = k_ff.diagonal()
    scale = float(np.max(diag / np.where(mass > 0, mass, np.inf), initial=0.0))
    if scale == 0.0:
        return 0.0, 0.0
    # ω_max²: the largest of M⁻¹K on the translations (condensation only lowers it a little:
    # an upper bound from the Gershgorin-like diagonal scale is enough for the ratio)
    shift = 1.0e-9 * scale
    # rotations carry no mass: a tiny stiffness on them keeps the shifted matrix invertible
    # where a rotation is free (spin of a rattler, gear modes of a lattice)
    rot_floor = 1.0e-12 * float(np.max(diag[~is_trans], initial=0.0))
    shifted = (k_ff + shift * m_op + sp.diags(np.where(is_trans, 0.0, rot_floor))).tocsc()
    lu = spla.splu(shifted)
    trans = np.flatnonzero(is_trans)
    # the translations' generalised problem K_c x = λ M x, K_c the rotations condensed out:
    # (K + shift M)⁻¹ M restricted to the translations has eigenvalues 1/(λ + shift)
    # M^½ (K_c + shift M)⁻¹ M^½ is the inverse of M^-½ (K_c + shift M) M^-½
    sqrt_m = np.sqrt(mass[trans])

    def reduced(v):
        full = np.zeros(len(free))
        full[trans] = v * sqrt_m
        return lu.solve(full)[trans] * sqrt_m

    red = spla.LinearOperator((len(trans), len(trans)), matvec=reduced, dtype=float)
    top = spla.eigsh(red, k=1, which="LA", return_eigenvectors=False, tol=1e-8,
                     maxiter=5000)[0] if len(trans) > 1 else reduced(np.ones(1))[0]
    lam_min = max(1.0 / float(top) - shift, 0.0)
    lam_max = _largest(k_ff[trans][:, trans], mass[trans])
    return float(np.sqrt(lam_min)), float(np.sqrt(lam_max))


def _largest(k_tt, mass) -> float:
    """λ_max of M⁻¹K on the translations (rotations held: an upper bound of the condensed
    one, within a factor of order one)."""
    inv = sp.diags(1.0 / np.sqrt(mass))
    a = (inv @ k_tt @ inv).tocsr()
    if a.shape[0] < 3:
        return float(np.max(np.linalg.eigvalsh(a.toarray())))
    return float(spla.eigsh(a, k=1, which="LA", return_eigenvectors=False, tol=1e-6)[0])


@dataclass
class NetworkCheck:
    """What :func:`check_network` found. coordination: mean bonds per particle (free ones
    when some are prescribed); isostatic: z_iso; rattlers, loose_clusters, loose_particles:
    counts; joins_groups: whether one bonded part holds a particle of every prescribed group
    (None without two groups); lowest, highest: ω_min, ω_max in rad/s at unit law modulus
    (1 Pa) and the built masses."""

    particles: int
    bonds: int
    coordination: float
    isostatic: float
    needed_bonds: int
    rattlers: int
    loose_clusters: int
    loose_particles: int
    joins_groups: bool | None
    lowest: float
    highest: float
    free_body: bool = False

    @property
    def frequency_ratio(self) -> float:
        """ω_min/ω_max (0 for a floppy network)."""
        return self.lowest / self.highest if self.highest > 0 else 0.0

    @property
    def floppy(self) -> bool:
        """The backbone (rattlers and loose clusters left out) has no stiffness against some
        motion: a zero mode, or no bonded path joins the prescribed groups."""
        if self.free_body:
            return bool(self.coordination < self.isostatic or self.loose_clusters)
        return bool(self.joins_groups is False or self.frequency_ratio < FLOPPY_FREQUENCY_RATIO)

    def problems(self) -> list[str]:
        """Why the network is floppy, one phrase each (empty when it is not)."""
        out = []
        if not self.floppy:
            return out
        if self.coordination < self.isostatic:
            out.append(f"coordination {self.coordination:.3g} bonds a particle, below the "
                       f"{self.isostatic:g} a rigid network needs")
        if self.joins_groups is False:
            out.append("no bonded path of held particles joins the prescribed groups (the "
                       "plates)")
        elif not self.free_body and self.frequency_ratio < FLOPPY_FREQUENCY_RATIO:
            out.append(f"its lowest eigenfrequency is {self.frequency_ratio:.2g} × the highest "
                       "(a floppy mode)")
        return out + self.doubts()

    def doubts(self) -> list[str]:
        """What a rigid network may still get wrong: rattlers and loose clusters (no stress,
        their own modes free), a coordination within 1 of the isostatic one (not for a free
        body: its free surface alone lowers it, to 4.9 on a 4 × 4 × 20 cubic column)."""
        out = []
        if self.rattlers:
            out.append(f"{self.rattlers} of {self.particles} particles are rattlers (held by "
                       f"fewer than {self.needed_bonds} bonds)")
        if self.loose_clusters:
            out.append(f"{self.loose_clusters} bonded clusters ({self.loose_particles} "
                       "particles) are joined to nothing held")
        if not self.free_body and self.isostatic <= self.coordination < self.isostatic + 1.0:
            out.append(f"coordination {self.coordination:.3g} is near the isostatic "
                       f"{self.isostatic:g}" + ("" if self.free_body else
                       f" (lowest/highest eigenfrequency {self.frequency_ratio:.3g})"))
        return out

    def summary(self) -> str:
        """One line: the counts and frequencies."""
        text = (f"{self.particles} particles, {self.bonds} bonds, coordination "
                f"{self.coordination:.3g} (isostatic {self.isostatic:g}), {self.rattlers} "
                f"rattlers, {self.loose_clusters} loose clusters")
        if self.free_body:
            return text + " (a free body: eigenfrequencies not checked)"
        return text + f", lowest/highest eigenfrequency {self.frequency_ratio:.3g}"



def backbone(system, keep: np.ndarray):
    """The sub-network of the particles ``keep`` (N,) bool and the bonds between them, as a
    :class:`tibpm.sample.system.BondedSystem` (particles renumbered in order)."""
    import dataclasses

    index = np.cumsum(keep) - 1
    bond = keep[system.bond_i] & keep[system.bond_j]
    return dataclasses.replace(
        system, position=system.position[keep], radius=system.radius[keep],
        mass=system.mass[keep], inertia=system.inertia[keep], group=system.group[keep],
        bond_i=index[system.bond_i[bond]], bond_j=index[system.bond_j[bond]],
        rest_length=system.rest_length[bond], bond_radius=system.bond_radius[bond])


def _components(system):
    n = system.n_particles
    graph = sp.coo_matrix((np.ones(system.n_bonds), (system.bond_i, system.bond_j)),
                          shape=(n, n))
    return csgraph.connected_components(graph, directed=False)[1]


#: the checks by the content of the network and the arguments (a sweep's tasks share a sample)
_CHECKS = ContentMemo()


def check_network(system, prescribed_groups=(), *, alpha: float = 1.0,
                  tangential: bool = True, moments: bool = False,
                  free_body: bool = False) -> NetworkCheck:
    """The :class:`NetworkCheck` of ``system`` (a :class:`tibpm.sample.system.BondedSystem`),
    the particles of ``prescribed_groups`` held; its eigenfrequencies are the backbone's
    (rattlers and loose clusters left out: their own modes are free by definition). free_body:
    an open sample with nothing prescribed (see the module docstring): coordination over all
    particles, no eigenfrequencies."""
    key = content_key(system, tuple(prescribed_groups), alpha, tangential, moments, free_body)
    return _CHECKS.get(key, lambda: _check_network(system, prescribed_groups, alpha, tangential,
                                                   moments, free_body))


def _check_network(system, prescribed_groups, alpha, tangential, moments, free_body
                   ) -> NetworkCheck:
    group = system.group
    prescribed = np.isin(group, list(prescribed_groups))
    need = bonds_to_hold(tangential, moments)
    rattled = rattlers(system, prescribed, need)
    n_loose, loose = loose_clusters(system, prescribed, rattled)
    p_loose = int(loose.sum())
    core = backbone(system, ~rattled & ~loose)
    if core.n_particles == 0:
        core = system
    core_prescribed = np.isin(core.group, list(prescribed_groups))
    joins = None
    groups = [g for g in prescribed_groups if np.any(group == g)]
    if len(groups) >= 2:
        label = _components(core)
        shared = set(label[core.group == groups[0]])
        for g in groups[1:]:
            shared &= set(label[core.group == g])
        joins = bool(shared)
    counted = ~core_prescribed if core_prescribed.any() else np.ones(core.n_particles, bool)
    z = float(np.mean(core.coordination()[counted])) if counted.any() else 0.0
    if free_body:
        z, (lowest, highest) = 2.0 * system.n_bonds / max(system.n_particles, 1), (np.nan,) * 2
    else:
        lowest, highest = (eigenfrequency_range(core, core_prescribed, alpha=alpha,
                                                tangential=tangential, moments=moments)
                           if core.n_bonds else (0.0, 0.0))
    return NetworkCheck(system.n_particles, system.n_bonds, z,
                        isostatic_coordination(tangential, moments), need,
                        int(rattled.sum()), n_loose, p_loose, joins, lowest, highest, free_body)
