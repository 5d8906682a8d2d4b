"""What the process scenes (``extrusion``, ``gravity_flow``) share: the closed cup of plane walls
around a packing, the stable time step with walls and mass scaling, the uniaxial-strain
factor of the material, and the particle snapshots (netCDF arrays and VTK files).

The cup: a bottom plane under the packing and four side planes at its faces, all touching
the outer particles with zero overlap at t = 0 (frictionless by default: the lateral walls
then hold the lateral strain at zero and take no shear, so the sample is in uniaxial strain
and its stiffness is the confined modulus M = C33 × the law, :func:`uniaxial_strain_factor`).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from tibpm.scenes.schema import Scene, SceneError, Spec
from tibpm.scenes import build as common

#: [run] keys of the cup's walls and the snapshots, shared by both scenes
CUP_SCHEMA = {
    "wall_modulus": Spec("float", "Young's modulus E of the walls and of the particles' "
                                  "contact with them (Hertz; stiffer: less contact "
                                  "compliance, smaller Δt); 0: derived, max(1e8 Pa, 20 × the "
                                  "bond law's glassy modulus)", "Pa", ge=0),
    "wall_friction": Spec("float", "Coulomb friction of the walls (0: frictionless, the "
                                   "uniaxial-strain comparison)", ge=0),
    "wall_restitution": Spec("float", "restitution of a particle–wall impact", gt=0, le=1),
    "samples": Spec("int", "recorded samples per phase", ge=4),
    "snapshots": Spec("int", "particle snapshots (netCDF and VTK): the start, the end and "
                             "evenly between (extrusion: the end of compression is one of "
                             "them)", ge=2, le=50),
    "vtk": Spec("bool", "write VTK particle and bond files at the snapshots (meshio)"),
}


def check_cup(scene: Scene, allowed=()):
    """The cup scenes take a cubic or fcc lattice or a random packing, no periodic axis; they
    build their own walls (the [run] wall keys) and refuse the scene-wide process sections
    other than ``allowed`` (names), naming them. [volumetric] is taken (:func:`cup_volumetric`)."""
    from tibpm.scenes.term_sections import given_process_sections

    common.check_packing(scene)
    common.check_time(scene)
    given = [name for name in given_process_sections(scene.sections) if name not in allowed]
    if given:
        raise SceneError(f"[{given[0]}] {scene.sections[given[0]]!r}: the cup scenes build "
                         "their own walls; use the [run] keys wall_modulus, wall_friction, "
                         "break_strain (and local_damping in gravity_flow)")
    if scene["packing"]["kind"] != "random" and min(scene["packing"]["cells"]) < 1:
        raise SceneError(f"packing.cells = {scene['packing']['cells']}: need ≥ 1 per axis")


def build_sample(scene: Scene):
    """(system, law, lo (3,) m, hi (3,) m): the bonded sample and the box its spheres fill
    (lo = min(x − r), hi = max(x + r) per axis)."""
    x, r, box = common.make_packing(scene)
    system = common.make_system(scene, x, r, box)
    lo = (system.position - system.radius[:, None]).min(axis=0)
    hi = (system.position + system.radius[:, None]).max(axis=0)
    return system, common.scene_bond_law(scene), lo, hi


#: derived walls (``run.wall_modulus`` = 0): E = this × the bond law's glassy modulus, at
#: least the scene's floor. The walls' share of the strain depends on E/modulus and the strain
#: alone (Hertz δ ∝ (σ/E)^(2/3), σ ∝ modulus × strain), so a fixed ratio keeps it whatever the
#: material. 20: under the packaged scenes' own ratios (extrusion 1e8/4.008e6 = 24.9,
#: squeeze_flow 1e6/4.4e4 = 22.7), whose walls thus stay at their floors
WALL_GLASSY_RATIO = 20.0
#: the floor of derived walls in the cup scenes (Pa)
WALL_MODULUS_FLOOR = 1.0e8


def wall_modulus(run: dict, law, floor: float = WALL_MODULUS_FLOOR) -> tuple[float, str]:
    """(E Pa, how): ``run.wall_modulus`` where it is > 0, else the derived
    max(``floor``, :data:`WALL_GLASSY_RATIO` × :func:`glassy_modulus` of ``law``, the bond
    law), with the words of how it was taken."""
    given = run["wall_modulus"]
    if given > 0:
        return float(given), "run.wall_modulus"
    e_law = glassy_modulus(law)
    scaled = WALL_GLASSY_RATIO * e_law
    e = max(float(floor), scaled)
    which = (f"{WALL_GLASSY_RATIO:g} × the law's glassy modulus {e_law:.4g} Pa, above the "
             f"floor {floor:g} Pa" if scaled > floor else
             f"the floor {floor:g} Pa ({WALL_GLASSY_RATIO:g} × the law's glassy modulus "
             f"{e_law:.4g} Pa is {scaled:.3g} Pa)")
    return e, f"derived (run.wall_modulus = 0): {which}"


def resolved_run(run: dict, law, floor: float = WALL_MODULUS_FLOOR) -> dict:
    """A copy of the [run] section with ``wall_modulus`` the walls' E (:func:`wall_modulus`)."""
    return {**run, "wall_modulus": wall_modulus(run, law, floor)[0]}


def note_wall_modulus(scene: Scene, law, floor: float = WALL_MODULUS_FLOOR):
    """Note (``scene.notes``) the derived walls' E and how it was taken; nothing where
    ``run.wall_modulus`` is given."""
    e, how = wall_modulus(scene["run"], law, floor)
    if scene["run"]["wall_modulus"] <= 0:
        scene.notes.append(f"the walls' E = {e:.4g} Pa, {how}")


def wall_attrs(run: dict, law, floor: float = WALL_MODULUS_FLOOR) -> dict:
    """The record's attributes of the walls' E: ``wall_modulus_Pa`` and how it was taken."""
    e, how = wall_modulus(run, law, floor)
    return {"wall_modulus_Pa": e, "wall_modulus_source": how}


def wall_material(run: dict):
    """The walls' contact material; ``run`` resolved (:func:`resolved_run`: E > 0)."""
    from tibpm.engine import ContactMaterial

    if not run["wall_modulus"] > 0:
        raise ValueError(f"run.wall_modulus = {run['wall_modulus']!r}: resolve it first "
                         "(resolved_run)")
    return ContactMaterial(E=run["wall_modulus"], nu=0.3, restitution=run["wall_restitution"],
                           friction=run["wall_friction"])


def cup_walls(lo, hi, material, plate_motion=None, orifice: float = 0.0,
              catch_depth: float = 0.0) -> tuple[list, dict]:
    """(walls, index): the bottom at z = lo_z (index "bottom": its walls), the four side
    planes ("sides"), and with ``plate_motion`` a plate at z = hi_z facing down ("plate")
    that follows it. ``orifice`` > 0 (m): the outlet, a slot of that width along y through the
    middle of the bottom, which is then two rectangles (else one plane). ``catch_depth`` > 0
    (m): the side walls end at the bottom (rectangles from lo_z up to hi_z + (hi_z − lo_z),
    so what left through the outlet touches none of them and their force is the container's
    alone) and a catch floor ("floor", a plane) lies that far below the bottom."""
    from tibpm.engine import Wall

    if orifice > 0:
        wx, wy = hi[0] - lo[0], hi[1] - lo[1]
        if not orifice < wx:
            raise SceneError(f"run.orifice = {orifice:g} m: must be narrower than the cup "
                             f"({wx:g} m along x)")
        cx, cy, pad = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), max(wx, wy)
        # two strips, from under the side walls (pad) to the slot's edges at cx ± orifice/2
        left = (lo[0] - pad, cx - 0.5 * orifice)
        right = (cx + 0.5 * orifice, hi[0] + pad)
        bottom = [Wall("rectangle", (0.5 * (a + b), cy, lo[2]), (0, 0, 1),
                       size=(b - a, wy + 2 * pad), material=material) for a, b in (left, right)]
    else:
        bottom = [Wall("plane", (0.0, 0.0, lo[2]), (0, 0, 1), material=material)]
    if catch_depth > 0:
        sides = container_sides(lo, hi, material)
    else:
        sides = [Wall("plane", (lo[0], 0.0, 0.0), (1, 0, 0), material=material),
                 Wall("plane", (hi[0], 0.0, 0.0), (-1, 0, 0), material=material),
                 Wall("plane", (0.0, lo[1], 0.0), (0, 1, 0), material=material),
                 Wall("plane", (0.0, hi[1], 0.0), (0, -1, 0), material=material)]
    walls = bottom + sides
    index = {"bottom": list(range(len(bottom))),
             "sides": list(range(len(bottom), len(walls)))}
    if catch_depth > 0:
        walls.append(Wall("plane", (0.0, 0.0, lo[2] - catch_depth), (0, 0, 1),
                          material=material))
        index["floor"] = len(walls) - 1
    if plate_motion is not None:
        walls.append(Wall("plane", (0.0, 0.0, hi[2]), (0, 0, -1), material=material,
                          motion=plate_motion))
        index["plate"] = len(walls) - 1
    return walls, index


def container_sides(lo, hi, material) -> list:
    """The four side walls of the cup as rectangles from its bottom z = lo_z up to
    hi_z + (hi_z − lo_z), a little wider than the cup (two-sided; the inner faces at the
    packing's faces)."""
    from tibpm.engine import Wall

    h = float(hi[2] - lo[2])
    zc, height = float(lo[2]) + h, 2 * h
    cx, cy = 0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])
    wx, wy = float(hi[0] - lo[0]), float(hi[1] - lo[1])
    pad = 0.5 * min(wx, wy)
    out = []
    for x, n in ((lo[0], 1), (hi[0], -1)):
        out.append(Wall("rectangle", (x, cy, zc), (n, 0, 0), size=(wy + 2 * pad, height),
                        edge=(0, 1, 0), material=material))
    for y, n in ((lo[1], 1), (hi[1], -1)):
        out.append(Wall("rectangle", (cx, y, zc), (0, n, 0), size=(wx + 2 * pad, height),
                        edge=(1, 0, 0), material=material))
    return out


def walls_term(walls, run: dict):
    from tibpm.engine import Walls

    return Walls(walls, wall_material(run), "hertz", tangential=run["wall_friction"] > 0)


def cup_describe_terms(scene: Scene, plate: bool, extra=(), mass_scale: float = 1.0,
                    orifice: float = 0.0, catch_depth: float = 0.0) -> list[str]:
    """The words of what a cup scene compiles (``tibpm scene describe``): the bonds, the
    scene's gravity, the cup's walls (with ``plate``, the moving plate) and ``extra`` terms,
    built as the run builds them, without Taichi."""
    from tibpm.engine import Motion
    from tibpm.engine.catalog import compiled_terms

    x, r, _ = common.make_packing(scene)
    lo, hi = (x - r[:, None]).min(axis=0), (x + r[:, None]).max(axis=0)
    law = common.scene_bond_law(scene)
    run = resolved_run(scene["run"], law)
    walls, _ = cup_walls(lo, hi, wall_material(run), Motion() if plate else None,
                         orifice, catch_depth)
    terms = common.scene_terms(scene, mass_scale) + [walls_term(walls, run)]
    f = common.bond_flags(scene)
    return compiled_terms(law, f["alpha"], f["tangential"], f["moments"], (),
                          terms + [t for t in extra if t is not None])


def time_step(scene: Scene, system, law, walls, mass_scale: float,
              restoring=None) -> tuple[float, float]:
    """(Δt, Δt_crit) s: the safety factor × the smaller of the bonds' limit (masses × S; with
    ``restoring``, a volumetric term's linear force u -> f (N, 3), bonds and term together) and
    the walls' contact limit at 1 % overlap (which also grows as √S)."""
    from tibpm.mechanics.stable_dt import critical_time_step

    scaled = dataclasses.replace(system, mass=system.mass * mass_scale,
                                 inertia=system.inertia * mass_scale)
    dt_bonds = critical_time_step(scaled, law, **common.bond_flags(scene), extra=restoring)
    crit = min(dt_bonds, walls_time_step(system, walls, mass_scale))
    return scene["time"]["safety_factor"] * crit, crit


def walls_time_step(system, walls, mass_scale: float) -> float:
    """2/ω (s) of the walls' contact with the lightest particle (masses × ``mass_scale``) at
    the walls' largest overlap, before the safety factor."""
    from tibpm.engine.contact_law import contact_omega

    p = int(np.argmin(system.mass))
    r, m = float(system.radius[p]), float(system.mass[p]) * mass_scale
    return min(2.0 / contact_omega(c, walls.model, r, m, walls.max_overlap * r)
               for c in walls.constants)


#: the walls' estimated error of the stress (a share of the largest expected stress) above
#: which a soft wall is warned about
WALL_STRAIN_SHARE = 0.005


def glassy_modulus(law) -> float:
    """The law's instantaneous modulus (Pa): k_e + Σ k of its Maxwell arms, else |G*| at
    1e12 rad/s."""
    arms = law.as_maxwell_arms()
    if arms is None:
        return float(abs(complex(law.complex_modulus(1.0e12))))
    return float(arms["k_e"] + np.sum(arms["k"]))


def check_walls(scene: Scene, expected_stress, end_walls: int, reference_modulus, ramp=None):
    """Before any work, note (``scene.notes``) the derived walls' E (:func:`note_wall_modulus`)
    and when the walls' contact limit sets Δt (:func:`_note_walls_set_dt`), and warn when the
    walls are soft enough to err the stress by more than :data:`WALL_STRAIN_SHARE` of the
    largest expected stress, naming the E that would do. ``end_walls`` walls (bottom, plate)
    each indented by the Hertz overlap of one column's force
    (:func:`~tibpm.mechanics.wall_compliance.hertz_column_coefficient`), the sample's modulus
    k⟨πR_b²/L²⟩ × the law.
    ``ramp`` = (v_plate m/s, sample times (n,) s), where the scene compresses at a constant
    speed from rest and the law has Maxwell arms: :func:`_ramp_lag`. Else
    ``expected_stress(system, modulus)`` (Pa), the load at the strain σ/modulus, modulus =
    k⟨πR_b²/L²⟩ with k = ``reference_modulus(law)`` (the law's |G*| at the scene's time
    scale): :func:`_static_share`. Bonds alone (a volumetric term shortens the bonds' Δt
    further)."""
    from tibpm.mechanics.linear_prediction import prony
    from tibpm.mechanics.wall_compliance import hertz_column_coefficient

    system, law, lo, hi = build_sample(scene)
    note_wall_modulus(scene, law)
    run = resolved_run(scene["run"], law)
    walls = walls_term(cup_walls(lo, hi, wall_material(run))[0], run)
    e_wall, e_law = run["wall_modulus"], glassy_modulus(law)
    ratio = f"{e_wall / e_law:.3g} × the law's instantaneous modulus {e_law:.4g} Pa"
    named = ("run.wall_modulus" if scene["run"]["wall_modulus"] > 0
             else "the derived walls' E (run.wall_modulus = 0)")
    _note_walls_set_dt(scene, system, law, walls, f"{named} = {e_wall:g} Pa ({ratio})", e_wall)
    geometry = float(np.mean(np.pi * system.bond_radius ** 2 / system.rest_length ** 2))
    c_wall = hertz_column_coefficient(min(c[0] for c in walls.constants),
                                      float(system.radius.mean()))
    height = float(hi[2] - lo[2])
    try:
        prony(law)
    except ValueError:
        ramp = None
    if ramp is not None:
        error, at, stiffer = _ramp_lag(law, geometry, height, end_walls, c_wall, e_wall, *ramp)
    else:
        modulus = reference_modulus(law) * geometry
        sigma = float(expected_stress(system, modulus))
        if not sigma > 0:
            return
        error, at, stiffer = _static_share(sigma, modulus, height, end_walls, c_wall, e_wall)
    if error > WALL_STRAIN_SHARE:
        scene.warnings.append(
            f"{named} = {e_wall:g} Pa ({ratio}): {at}; raise run.wall_modulus (about "
            f"{stiffer:.2g} Pa for under {WALL_STRAIN_SHARE:.1%})")


def _note_walls_set_dt(scene: Scene, system, law, walls, named: str, e_wall: float):
    """Note when the walls' contact limit at their largest overlap sets Δt: a cost in steps,
    not in accuracy (stiffer walls are the more accurate), with the modulus at which the
    bonds would set it (Hertz: ω ∝ √E* at a fixed overlap, so Δt_walls ∝ 1/√E)."""
    from tibpm.engine.contact_law import contact_omega
    from tibpm.mechanics.stable_dt import critical_time_step

    dt_bonds = critical_time_step(system, law, **common.bond_flags(scene))
    p = int(np.argmin(system.mass))
    r, m = float(system.radius[p]), float(system.mass[p])
    dt_walls = min(2.0 / contact_omega(c, walls.model, r, m, walls.max_overlap * r)
                   for c in walls.constants)
    if dt_walls < dt_bonds:
        scene.notes.append(
            f"{named} sets Δt: the walls' contact limit at "
            f"{walls.max_overlap:.0%} overlap is {dt_walls:.3g} s, {dt_bonds / dt_walls:.3g} × "
            f"shorter than the bonds' {dt_bonds:.3g} s, so the run takes "
            f"{dt_bonds / dt_walls:.3g} × the steps the bonds need (stiffer walls take less of "
            f"the strain; the answer is not less accurate). Fewer steps: run.wall_modulus ≤ "
            f"{e_wall * (dt_walls / dt_bonds) ** 2:.3g} Pa (the bonds then set Δt)")


def _ramp_lag(law, geometry, height, end_walls, c_wall, e_wall, speed, times):
    """(error, words, E Pa) of a ramp at ``speed`` (m/s) sampled at ``times`` (s): the plate
    stress through the walls against rigid walls
    (:func:`~tibpm.mechanics.wall_compliance.walled_ramp_stress`, quasi-static: the walls take
    the most at the start, where their overlap is steep in the load), its largest lag as a
    share of the largest stress, and the E (c ∝ E^(−2/3), E* ∝ E taken) that gives 0.8 × the
    bound (``e_wall`` when within it)."""
    from scipy.optimize import brentq

    from tibpm.mechanics.linear_prediction import ramp_integral
    from tibpm.mechanics.wall_compliance import walled_ramp_stress

    times = np.asarray(times, float)
    rigid = ramp_integral(law, times, geometry) * speed / height

    def walled_error(c):
        walled, strain = walled_ramp_stress(law, geometry, speed, height, end_walls, c, times)
        return np.abs(rigid - walled) / rigid.max(), strain

    error, strain = walled_error(c_wall)
    w, stiffer = int(np.argmax(error)), e_wall
    if error[w] > WALL_STRAIN_SHARE:
        def excess(log_e):
            c = c_wall * (e_wall / np.exp(log_e)) ** (2 / 3)
            return float(walled_error(c)[0].max()) - 0.8 * WALL_STRAIN_SHARE

        lo_e = np.log(e_wall)
        hi_e = lo_e + np.log(error[w] / (0.8 * WALL_STRAIN_SHARE)) * 1.5
        while excess(hi_e) > 0:       # a share near 1 falls slower than E^(−2/3)
            lo_e, hi_e = hi_e, hi_e + np.log(10.0)
        stiffer = float(np.exp(brentq(excess, lo_e, hi_e, xtol=0.01)))
    share = 1.0 - strain[w] * height / (speed * times[w])
    at = (f"at the expected {rigid[w]:.3g} Pa of sample {w + 1} of {len(times)} "
          f"(t = {times[w]:.3g} s) the walls' Hertz overlaps take {share:.1%} of the "
          f"plate's travel, so the stress lags the prediction, which gives the whole "
          f"travel to the sample, by about {error[w]:.2%} of the largest expected stress "
          f"{rigid.max():.3g} Pa")
    return float(error[w]), at, stiffer


def _static_share(sigma, modulus, height, end_walls, c_wall, e_wall):
    """(share, words, E Pa) of a static load ``sigma`` (Pa) on a sample of ``modulus`` (Pa):
    the walls' overlaps' share of the strain n δ/(n δ + ε h), and the E of the share 0.8 ×
    the bound (the overlap's ratio to the squeeze, δ ∝ E^(−2/3))."""
    delta = c_wall * sigma ** (2 / 3)
    squeeze = sigma / modulus * height
    share = end_walls * delta / (end_walls * delta + squeeze)
    target = 0.8 * WALL_STRAIN_SHARE
    stiffer = e_wall * ((share / (1 - share)) / (target / (1 - target))) ** 1.5
    at = (f"at the expected {sigma:.3g} Pa the walls' Hertz overlap {delta:.3g} m takes "
          f"{share:.1%} of the strain (the sample {squeeze:.3g} m), which the "
          "prediction gives to the sample")
    return share, at, stiffer


def uniaxial_strain_factor(scene: Scene) -> tuple[float, np.ndarray]:
    """(M/k, C (6, 6)): the uniaxial-strain factor of the scene's packing made fully periodic
    (static homogenisation, tibpm.mechanics.network_solver) and its Voigt stiffness."""
    from tibpm.mechanics.network_solver import homogenise
    from tibpm.mechanics.linear_prediction import mode_factor

    c = homogenise(common.periodic_bulk(scene), **common.bond_flags(scene))
    return mode_factor(c, "uniaxial_strain"), c


def walled_strain_factor(scene: Scene) -> float:
    """σ/ε per unit law modulus of the scene's own sample in the cup, walls rigid and
    frictionless (:func:`tibpm.mechanics.network_solver.walled_response`; ε the plate strain
    u/H_bond): the uniaxial-strain factor with the walls' boundary layers of this very
    packing, where :func:`uniaxial_strain_factor` is the periodic bulk's. Bonds alone."""
    from tibpm.mechanics.network_solver import walled_response

    system, _, lo, hi = build_sample(scene)
    return walled_response(system, (0, 1, 2), lo, hi, 2, **common.bond_flags(scene)).modulus


def cup_volumetric(scene: Scene, reference_modulus: float):
    """(term, info) of the scene's [volumetric] section, or (None, {}): ``bulk_modulus`` K (Pa)
    as given, or ``poisson_ratio`` ν: K = r × ``reference_modulus`` (Pa; the law's |G*| at
    the scene's time scale, which each scene names), r = K/k at which the periodic bulk of the
    packing has that ν (:func:`tibpm.scenes.build.volumetric_term`)."""
    if scene.sections.get("volumetric_law"):
        raise SceneError(f"[volumetric_law] {scene['volumetric_law']}: the cup scenes take an "
                         "elastic K (their prediction's K_c); give volumetric.bulk_modulus or "
                         "volumetric.poisson_ratio")
    if not scene.sections.get("volumetric"):
        return None, {}
    term, info = common.volumetric_term(scene, common.periodic_bulk(scene), reference_modulus,
                                        common.bond_flags(scene))
    if "poisson_ratio_target" in info:
        info["volumetric_reference_modulus"] = float(reference_modulus)
    return term, info


def confined_term_modulus(system, restoring, area: float) -> float:
    """K_c (Pa): the volumetric term's share of the plate stress per unit uniaxial strain
    under the affine field u_z = −ε (z − z_min) (lateral displacements held by the walls):
    K_c = uᵀHu/(ε² H_bond A), H the term's stiffness (−``restoring``), H_bond the centres'
    height, A (m²) the cup's cross-section. For the nodal-volume term J − 1 = −ε at every node,
    so K_c = K × V_tess/(H_bond A): K × the hull of the centres' cross-section over the cup's
    (the outer half-particle shell has no tessellation). Exact where the deformation is affine
    (a cubic lattice: each column a chain, the term's interior forces cancel); an affine
    estimate on a random packing (non-affine relaxation lowers it; in the periodic bulk by
    nothing measurable, results/process.md). The bonds kind's surface particles, whose bonds
    are missing on the outer side, overstate their dilatation: K_c = 2.2 K on a 2 × 2 column
    (every particle on the surface), and the deformation is then not affine (1.8 % off the
    prediction at 1e10 Pa walls, measured), one reason the nodal kind is the default."""
    z = system.position[:, 2]
    h_bond = float(z.max() - z.min())
    u = np.zeros_like(system.position)
    u[:, 2] = -(z - z.min())   # unit strain
    energy2 = -float(np.sum(u * restoring(u)))
    return energy2 / (h_bond * area)


def volumetric_attrs(bulk: float, info: dict) -> dict:
    """The record attributes of a volumetric term (none without one: the default records stay
    as they were)."""
    if not info:
        return {}
    return {**info, "volumetric_confined_modulus_Pa": float(bulk)}


def snapshot_times(t_end: float, count: int, extra=()) -> np.ndarray:
    """Exactly ``count`` instants over [0, t_end], sorted: 0, t_end and evenly between, except
    that each ``extra`` instant takes the place of the nearest one between (none when
    ``count`` is 2), so ``run.snapshots`` is the number of snapshots in every scene."""
    times = np.linspace(0.0, t_end, count)
    between = list(range(1, count - 1))
    for t in extra:
        if not between or np.isclose(times, t, rtol=1e-9, atol=0.0).any():
            continue
        k = min(between, key=lambda i: abs(times[i] - t))
        times[k] = t
        between.remove(k)
    return np.sort(times)


class Snapshots:
    """Particle states at given instants: taken at the first sample at or after each instant
    (:meth:`offer`), kept as arrays and, with ``vtk_dir``, written as VTK files
    (tibpm.io.vtk)."""

    def __init__(self, times, reference, radius, bond_i, bond_j, vtk_dir=None, stem="scene"):
        self.wanted = list(np.asarray(times, float))
        self.reference, self.radius = np.asarray(reference), np.asarray(radius)
        self.bond_i, self.bond_j = bond_i, bond_j
        self.vtk_dir, self.stem = vtk_dir, stem
        self.time, self.position, self.velocity, self.files = [], [], [], []
        self.vtk_failed = False

    def offer(self, sim, broken=None):
        """Take a snapshot if the clock has reached the next wanted instant."""
        tol = 0.5 * sim.dt
        if not self.wanted or sim.time + tol < self.wanted[0]:
            return
        while self.wanted and sim.time + tol >= self.wanted[0]:
            self.wanted.pop(0)
        x, v = sim.x.to_numpy(), sim.v.to_numpy()
        self.time.append(sim.time)
        self.position.append(x)
        self.velocity.append(v)
        if self.vtk_dir is not None:
            self._write_vtk(sim, x, v, broken)

    def _write_vtk(self, sim, x, v, broken):
        """Write the VTK files of the last snapshot; one that cannot be written warns once on
        stderr and the run goes on (the record keeps every snapshot)."""
        from tibpm.io.vtk import write_snapshot

        bf = sim.bond_forces()
        try:
            paths = write_snapshot(self.vtk_dir, self.stem, len(self.time) - 1, x, self.radius,
                                   v, self.reference, self.bond_i, self.bond_j, bf["force"],
                                   bf["normal"], broken)
        except OSError as exc:
            if not self.vtk_failed:
                print(f"tibpm: warning: VTK snapshot {len(self.time) - 1} not written in "
                      f"{self.vtk_dir} ({exc.strerror or exc}); the run goes on, the record "
                      "keeps the snapshots", file=sys.stderr, flush=True)
            self.vtk_failed = True
            return
        self.files.extend(str(p) for p in paths)

    def variables(self, variable) -> dict:
        """The record's snapshot variables (dims snapshot, particle, axis)."""
        n = len(self.reference)
        pos = np.array(self.position) if self.position else np.zeros((0, n, 3))
        vel = np.array(self.velocity) if self.velocity else np.zeros((0, n, 3))
        return {"snapshot_time": variable("snapshot", self.time, "s", "time of each snapshot"),
                "snapshot_position": variable(("snapshot", "particle", "axis"), pos, "m",
                                              "particle centres at the snapshots"),
                "snapshot_velocity": variable(("snapshot", "particle", "axis"), vel, "m/s",
                                              "particle velocities at the snapshots"),
                "radius": variable("particle", self.radius, "m", "particle radius")}


def broken_mask(breakage, n_bonds: int):
    """(B,) bool of broken bonds, or None without a breakage term."""
    if breakage is None:
        return None
    return breakage.broken_time.to_numpy()[:n_bonds] >= 0.0


def json_list(items) -> str:
    """A list as the JSON text of a record attribute."""
    from tibpm.io.record import json_attr

    return json_attr(list(items))


def prediction_band(scene: Scene, prediction):
    """(low, high, method) of the 95 % band of ``prediction(law)`` (an array, the scene's exact
    prediction for a bond law) from law.file's ``[meta] covariance`` (tibpm calibrate): the
    linearised covariance of the calibration carried to the prediction (q ± t · sd; the same
    log covariance for the bond law and a temperature-shifted law); None without one."""
    if not scene.law_covariance:
        return None
    from tibpm.analysis.uncertainty import covariance_from_meta
    from tibpm.laws import make_law

    try:
        cov = covariance_from_meta(scene.law_name, common.bond_law_params(scene),
                                   scene.law_covariance)
    except ValueError as exc:
        raise SceneError(f"law.file = {scene['law'].get('file')!r}: {exc}") from None
    _, low, high = cov.interval(lambda p: prediction(make_law(scene.law_name, p)), log=False)
    return low, high, f"{100 * cov.level:g} % band of law.file's calibration ({cov.method})"
