"""The scenes' ``[kernel_stress]`` section: the material carried by the particles' own stress on
their present neighbours (:class:`~tibpm.engine.terms.kernel_stress.KernelStress`) instead of
bonds, for flow at large strain.

The law must be given as material moduli (``law.moduli = "material"``): its Maxwell arms are
the material's shear relaxation (G_i = k_i, λ_i = μ_i/k_i; k_e an elastic arm). Keys:
``support`` (the kernel's support radius over the particle spacing, default 2), and the bulk
modulus as ``bulk_modulus`` K (Pa) or ``poisson_ratio`` ν at the law's |G*(ω)| of the scene's
time scale, K = 2|G*|(1 + ν)/(3(1 − 2ν)); ``number_density`` (default false) bounds J by the
particles' number density, ``density_memory`` (default true) sets J itself to that bound (false:
the bound enters the pressure only, J stays the rate's); ``moment_floor`` θ (default 0) lifts the neighbour moment's
eigenvalues to at least θ (2π/21) R³ before inverting it (the regularised corrected gradient);
``core`` c (default 0: none) and ``core_stiffness`` κ (default 0.5) add a repulsion below c
particle spacings, stiffness κ K Δx (all three dimensionless; the term's text:
:class:`~tibpm.engine.terms.kernel_stress.KernelStress`). Each particle's share of the
material's volume at rest is the packing's box volume over the particle count (the spacing its
cube root).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from tibpm.scenes.schema import Scene, SceneError

#: the runners that build a [kernel_stress] material
KERNEL_RUNNERS = ("squeeze_flow", "gravity_flow", "extrusion")
#: the support over the particle spacing, when the section does not give it
DEFAULT_SUPPORT = 2.0
#: the repulsive core's stiffness over K Δx, when the section does not give it
DEFAULT_CORE_STIFFNESS = 0.5


def given(scene: Scene) -> bool:
    """Whether the scene carries its material by the kernel stress (``run.material``)."""
    return (scene.runner in KERNEL_RUNNERS
            and scene["run"].get("material", "bonds") == "kernel_stress")


def check(scene: Scene):
    """The section's keys fit together and the runner builds it (names what does not); the
    runner refuses the bonded network's sections itself."""
    keys = scene.sections.get("kernel_stress") or {}
    if keys and scene.runner not in KERNEL_RUNNERS:
        raise SceneError(f"[kernel_stress] {keys!r}: only the {', '.join(KERNEL_RUNNERS)} "
                         "scene carries its material by the kernel stress")
    if not given(scene):
        return
    if ("bulk_modulus" in keys) == ("poisson_ratio" in keys):
        raise SceneError(f"[kernel_stress] {keys!r}: give exactly one of bulk_modulus (Pa) "
                         "and poisson_ratio")
    if scene["law"].get("moduli", "bond") != "material":
        raise SceneError(f"law.moduli = {scene['law'].get('moduli', 'bond')!r}: [kernel_stress] "
                         "takes the law's arms as the material's (law.moduli = 'material')")
    for other in ("volumetric_law", "renewal", "breakage", "contacts"):
        if scene.sections.get(other):
            raise SceneError(f"[{other}] {scene.sections[other]!r} with run.material = "
                             "'kernel_stress': the kernel stress holds the volume and has no "
                             "bonds; leave it out (or run.material = 'bonds')")


def material_arms(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """(G (A,) Pa, λ (A,) s): the law's Maxwell arms and, when k_e > 0, an elastic arm
    (λ = inf)."""
    from tibpm.laws import make_law

    arms = make_law(scene.law_name, scene.law_params).as_maxwell_arms()
    if arms is None:
        raise SceneError(f"law.name = {scene.law_name!r}: [kernel_stress] needs a law with "
                         "Maxwell arms")
    k = np.atleast_1d(np.asarray(arms["k"], float))
    mu = np.atleast_1d(np.asarray(arms["mu"], float))
    g, lam = list(k), list(mu / k)
    if float(arms.get("k_e", 0.0)) > 0:
        g.append(float(arms["k_e"]))
        lam.append(np.inf)
    return np.asarray(g), np.asarray(lam)


def bulk_modulus(scene: Scene, omega: float) -> tuple[float, dict]:
    """(K Pa, the record's figures): the section's bulk_modulus, or poisson_ratio ν at the
    law's |G*(ω)| (ω rad/s)."""
    keys = scene["kernel_stress"]
    if "bulk_modulus" in keys:
        return float(keys["bulk_modulus"]), {"kernel_bulk_modulus_Pa": float(keys["bulk_modulus"])}
    g, lam = material_arms(scene)
    elastic = np.isinf(lam)
    w = omega * np.where(elastic, 0.0, lam)
    modulus = abs(complex(np.sum(g[elastic]) + np.sum((g * 1j * w / (1 + 1j * w))[~elastic])))
    nu = float(keys["poisson_ratio"])
    k = 2.0 * modulus * (1.0 + nu) / (3.0 * (1.0 - 2.0 * nu))
    return k, {"kernel_bulk_modulus_Pa": k, "kernel_poisson_ratio": nu,
               "kernel_reference_omega_rad_s": float(omega),
               "kernel_reference_modulus_Pa": modulus}


def unbonded(system):
    """The system without its bonds (the kernel stress carries the material)."""
    empty = np.zeros(0, int)
    return dataclasses.replace(system, bond_i=empty, bond_j=empty, rest_length=np.zeros(0),
                               bond_radius=np.zeros(0))


def reference_volume(box, n: int) -> float:
    """Each particle's share (m³) of the packing's box (2, 3) m."""
    return float(np.prod(np.asarray(box, float)[1] - np.asarray(box, float)[0])) / n


def term(scene: Scene, system, box, omega: float, mirrors=()):
    """(KernelStress, the record's figures) of the scene's section for ``system`` cut from the
    packing's ``box``; mirrors as :class:`KernelStress` takes them."""
    from tibpm.engine.terms.kernel_stress import KernelStress

    g, lam = material_arms(scene)
    k, info = bulk_modulus(scene, omega)
    v0 = reference_volume(box, system.n_particles)
    support = scene["kernel_stress"].get("support", DEFAULT_SUPPORT) * v0 ** (1.0 / 3.0)
    info.update(kernel_support_m=support, kernel_reference_volume_m3=v0)
    keys = scene["kernel_stress"]
    bound = bool(keys.get("number_density", False))
    memory = bool(keys.get("density_memory", True))
    floor = float(keys.get("moment_floor", 0.0))
    core = float(keys.get("core", 0.0))
    core_k = float(keys.get("core_stiffness", DEFAULT_CORE_STIFFNESS))
    info.update(kernel_number_density=int(bound), kernel_density_memory=int(memory),
                kernel_moment_floor=floor, kernel_core=core, kernel_core_stiffness=core_k)
    try:
        made = KernelStress(g, lam, k, support, v0, mirrors=mirrors, number_density=bound,
                            density_memory=memory, moment_floor=floor, core=core,
                            core_stiffness=core_k)
    except ValueError as exc:
        raise SceneError(f"[kernel_stress] {dict(keys)!r}: {exc}") from None
    return made, info


def stable_dt(term, system, mass_scale: float) -> float:
    """The term's stable Δt (s) at masses × ``mass_scale``, before the safety factor."""
    from tibpm.mechanics.kernel_formulas import stable_dt as formula

    v0 = np.broadcast_to(term.reference_volume, (system.n_particles,))
    return formula(term.bulk_modulus, term.shear_moduli, term.relaxation_times,
                   system.mass * mass_scale / v0, v0,
                   term.core_stiffness if term.core > 0 else 0.0)
