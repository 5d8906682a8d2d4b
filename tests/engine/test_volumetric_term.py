"""The volumetric term against its analytic answers: the dilatation of an affine
strain, its forces as the derivative of its energy, the moduli it adds to the periodic cubic
lattice (K to C11 and C12, nothing to C44: Poisson's ratio K/(k + 2K) in uniaxial stress),
the same state on the serial and the pool path, and the stable time step of bonds and term
together at ν = 0.49 (bounded at 0.95 of the estimate, caught at 1.1)."""

import dataclasses

import numpy as np
import pytest
from factories import periodic_cubic, periodic_random
from term_checks import assert_bounded_or_caught, assert_serial_and_pool_agree

from tibpm.mechanics import bond_dilatation as vol
from tibpm.engine import Simulation, Volumetric
from tibpm.laws import make_law
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

K_BOND = 1.0e6  # Pa, the elastic bonds' modulus
R = 0.5e-3


def periodic_lattice(cells=(4, 4, 4)):
    return periodic_cubic(cells, R)


def random_sample(seed=4):
    size = np.full(3, 4e-3)
    x, r, _ = random_packing(size, 0.5, 0.3e-3, 0.05e-3, seed=seed)
    return build_system(x, r, 1000.0, 1.2, np.array([np.zeros(3), size]))


def strained(sim, system, strain):
    """Particles and box of ``system`` moved by the affine diagonal ``strain`` (3,), forces
    computed there (nothing else moves); returns the term's dilatation."""
    f = np.eye(3) + np.diag(strain)
    sim.x.from_numpy(system.position @ f.T)
    sim.box[None] = (system.box_size * (1 + np.asarray(strain))).tolist()
    sim.compute_forces()


def virial_stress(sim, system, term, strain) -> np.ndarray:
    """(3, 3) Pa: (1/V) Σ_b f_b ⊗ d_b over the bonds' forces and the term's tensions."""
    f = np.eye(3) + np.diag(strain)
    x = system.position @ f.T
    sized = dataclasses.replace(system, position=x, box=system.box @ f.T)
    d = vol.bond_vectors(sized, x)
    dist = np.linalg.norm(d, axis=1)
    theta = vol.dilatation(sized, term.nbh, x)
    i, j = system.bond_i, system.bond_j
    tension = term.bulk_modulus * (term.nbh.volume[i] * theta[i] * term.nbh.c_i
                                   + term.nbh.volume[j] * theta[j] * term.nbh.c_j)
    f_term = (tension / dist)[:, None] * d
    f_bond = sim.bond_forces()["force"]
    volume = float(np.prod(sized.box_size))
    # the force on i from bond b pulls i toward j for tension: σ = (1/V) Σ F_on_i ⊗ d
    return np.einsum("bi,bj->ij", f_bond + f_term, d) / volume


@pytest.mark.parametrize("strain", [(1e-6, 1e-6, 1e-6), (2e-6, -1e-6, 3e-6)])
def test_dilatation_of_an_affine_strain_is_its_trace(taichi, strain):
    """θ = tr ε on every particle of the periodic cubic lattice (isotropic neighbourhoods) to
    1e-5 relative (second order in ε ~ 1e-6), in Taichi and in numpy."""
    system = periodic_lattice()
    term = Volumetric(1e7)
    sim = Simulation(system, make_law("elastic", {"k": K_BOND}), 1e-7, tangential=False,
                     terms=[term])
    strained(sim, system, strain)
    theta = term.theta.to_numpy()
    # bound: second order in ε ~ 1e-6 (measured 9.3e-11 and 1.2e-10)
    assert np.allclose(theta, sum(strain), rtol=1e-9, atol=0), (theta.min(), theta.max())
    f = np.eye(3) + np.diag(strain)
    sized = dataclasses.replace(system, box=system.box @ f.T)
    assert np.allclose(vol.dilatation(sized, term.nbh, system.position @ f.T), sum(strain),
                       rtol=1e-9, atol=0)     # measured 1.2e-10


def test_forces_are_minus_the_energy_gradient(taichi):
    """On a random packing displaced at random: the Taichi term's forces (total minus the bonds
    alone) = the numpy forces to 1e-10 of their largest, and those = −∂U/∂x by central
    differences to 1e-6."""
    system = random_sample()
    rng = np.random.default_rng(1)
    x = system.position + rng.normal(0.0, 2e-6, system.position.shape)
    law = make_law("elastic", {"k": K_BOND})
    term = Volumetric(3e7)
    with_term = Simulation(system, law, 1e-7, tangential=False, terms=[term])
    bonds_only = Simulation(system, law, 1e-7, tangential=False, accumulate="atomic")
    for sim in (with_term, bonds_only):
        sim.x.from_numpy(x)
        sim.compute_forces()
    f_term = with_term.state()["force"] - bonds_only.state()["force"]
    f_np = vol.forces(system, term.nbh, term.bulk_modulus, x)
    scale = np.abs(f_np).max()
    assert scale > 0 and np.abs(f_term - f_np).max() < 1e-10 * scale
    h, grad = 1e-9, np.zeros_like(x)
    for p in rng.choice(system.n_particles, 6, replace=False):
        for c in range(3):
            xp, xm = x.copy(), x.copy()
            xp[p, c] += h
            xm[p, c] -= h
            grad[p, c] = (vol.energy(system, term.nbh, term.bulk_modulus, xp)
                          - vol.energy(system, term.nbh, term.bulk_modulus, xm)) / (2 * h)
            assert abs(-grad[p, c] - f_np[p, c]) < 1e-9 * scale, (p, c)     # measured 1.3e-10


def test_cubic_lattice_moduli_and_poisson_ratio(taichi):
    """Periodic cubic lattice, elastic bonds k (normal channel only, area-matched: C11 = k,
    C12 = 0) plus the term K: uniaxial strain gives σ_zz = (k + K) ε and σ_xx = σ_yy = K ε to
    1e-5, so in uniaxial stress ν = C12/(C11 + C12) = K/(k + 2K)."""
    system = periodic_lattice()
    k_term = 2.0e6
    term = Volumetric(k_term)
    sim = Simulation(system, make_law("elastic", {"k": K_BOND}), 1e-7, tangential=False,
                     terms=[term])
    eps = 1e-6
    strained(sim, system, (0.0, 0.0, eps))
    sigma = virial_stress(sim, system, term, (0.0, 0.0, eps))
    assert abs(sigma[2, 2] / eps - (K_BOND + k_term)) < 1e-9 * (K_BOND + k_term)    # 9.3e-11
    assert abs(sigma[0, 0] / eps - k_term) < 1e-5 * k_term
    assert abs(sigma[1, 1] / eps - k_term) < 1e-5 * k_term
    c11, c12 = sigma[2, 2] / eps, sigma[0, 0] / eps
    nu = c12 / (c11 + c12)
    assert abs(nu - k_term / (K_BOND + 2 * k_term)) < 1e-6     # measured 2.4e-7


def test_serial_and_pool_paths_agree(taichi):
    """The same 200 steps on the serial path and on the thread pool (atomic adds):
    positions to 1e-10 of the largest displacement."""
    assert_serial_and_pool_agree(random_sample(seed=7), lambda: Volumetric(2e7))


@pytest.mark.parametrize("factor, stable", [(0.95, True), (1.1, False)])
def test_stable_step_at_poisson_049(taichi, factor, stable):
    """ν = 0.49 on the periodic cubic lattice with bonds in all channels (the stiffest case:
    K = 2G(1 + ν)/(3(1 − 2ν)) − K_bonds, G = αk/2, K_bonds = k/3, about 12 k; the
    stable Δt 0.61 of the bonds' alone): at 0.95 of the
    term's stable Δt, 1e5 steps from random velocities stay bounded (kinetic energy below 4
    times its start); at 1.1 the run stops with an InstabilityError."""
    system = periodic_lattice((3, 3, 3))
    alpha = 0.5
    k_term = vol.bulk_modulus_for_poisson(alpha * K_BOND / 2, K_BOND / 3, 0.49)
    term = Volumetric(k_term)
    law = make_law("elastic", {"k": K_BOND})
    sim = Simulation(system, law, 1e-8, alpha=alpha, tangential=True, moments=True,
                     terms=[term])
    dt_crit = term.stable_dt(sim)
    from tibpm.mechanics.stable_dt import critical_time_step

    bonds_alone = critical_time_step(system, law, alpha=alpha, tangential=True, moments=True)
    assert dt_crit < 0.7 * bonds_alone  # 0.61: the term is the stiffest part
    assert_bounded_or_caught(sim, dt_crit, factor, stable)


def test_static_oracle_with_the_term_on_the_cubic_lattice():
    """The static homogenisation with the term (``bulk_factors(..., bulk_ratio=r)``, numpy):
    on the periodic cubic lattice C11 = 1 + r, C12 = r, C44 = α/2 unchanged, ν = r/(1 + 2r),
    to 1e-12 (the closed form of the dynamic test above)."""
    from tibpm.mechanics.network_solver import bulk_factors

    system = periodic_lattice()
    alpha, r = 0.5, 2.0
    c = bulk_factors(system, alpha, True, True, bulk_ratio=r).stiffness
    assert abs(c[0, 0] - (1 + r)) < 1e-12 and abs(c[0, 1] - r) < 1e-12
    assert abs(c[3, 3] - alpha / 2) < 1e-12
    assert abs(c[0, 1] / (c[0, 0] + c[0, 1]) - r / (1 + 2 * r)) < 1e-12


def test_exact_weights_see_no_affine_shear():
    """Exact weights: θ_i = 0 under an affine simple shear (to 1e-5 of the strain) at every
    particle with six bonds or more (a random packing's bonds span the six strains), and θ_i = tr ε under a volumetric strain there;
    LPS's weights see the shear (θ up to a tenth of γ)."""
    system = random_sample()  # no periodic axis: an affine map moves every bond exactly
    gamma = 1e-7
    f = np.eye(3) + np.array([[0, gamma, 0], [0, 0, 0], [0, 0, 0]])
    sheared = system
    spans = system.coordination() >= 6
    exact = vol.neighbourhood(system, weights="exact")
    lps = vol.neighbourhood(system)
    theta = vol.dilatation(sheared, exact, system.position @ f.T)
    assert spans.sum() > 0.5 * system.n_particles
    assert np.abs(theta[spans]).max() < 1e-5 * gamma  # second order and rounding
    # bound: the LPS weights do see a shear (second order), a lower limit, not an accuracy
    assert np.abs(vol.dilatation(sheared, lps, system.position @ f.T)).max() > 1e-2 * gamma
    eps = 1e-8
    theta = vol.dilatation(system, exact, system.position * (1 + eps))
    assert np.allclose(theta[spans], 3 * eps, rtol=1e-12)      # measured 7e-14


def test_bulk_ratio_for_a_target_poisson_ratio():
    """The K/k the oracle finds gives the target ν to 1e-8 on a periodic random packing, K
    and k follow from a target G; a ν below the bonds' own is refused by name."""
    from tibpm.mechanics.volumetric_targets import bulk_ratio_for_poisson

    system = periodic_random()
    target = bulk_ratio_for_poisson(system, 0.3, 1.0, True, True)
    assert abs(target.factors.poisson_ratio - 0.3) < 1e-8
    k, k_vol = target.parameters(1e4)
    assert abs(k * target.factors.shear_factor - 1e4) < 1e-6
    assert abs(k_vol - target.bulk_ratio * k) < 1e-9 * k_vol
    with pytest.raises(ValueError, match="poisson_ratio = 0.001"):
        bulk_ratio_for_poisson(system, 0.001, 1.0, True, True)
