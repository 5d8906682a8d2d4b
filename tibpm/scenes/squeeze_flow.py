"""Scene ``squeeze_flow``: lubricated squeeze flow of a bonded sample between two plates.

A box of bonded material (the [packing]) stands on a fixed plane wall at its bottom; a plane
wall on its top moves down at ``run.plate_speed`` v (m/s) until the gap h(t) = h₀ − v t
reaches ``run.final_gap_ratio`` × h₀ (h₀ the material's height, m). The lateral faces are free;
the walls are frictionless by default (``run.wall_friction`` = 0: a homogeneous biaxial
extension, where the exact references of :mod:`tibpm.mechanics.squeeze_theory` hold).

Recorded against time (s): the plate force F (N, compression positive), the gap h (m), the
sample's volume V (m³: the parallel body of the centres' convex hull at their mean radius,
:func:`tibpm.mechanics.flowing_volumes.shelled_hull_volume`) and footprint radius √(A/π) (m, A
the x–y convex hull of the centres dilated by their mean radius), and beside them F of an incompressible Newtonian
fluid of the law's η₀ = Σμ_i, of the multi-mode Lodge fluid, and of the small-strain linear
prediction at ν = 1/2 (each for the measured V₀). The law must be given as material moduli
(``law.moduli = "material"``): the predictions take them. Keys: docs/process_scenes.md.

Optional: ``[contacts]`` (particle contacts; with renewal between every pair,
``exclude_bonded = false``) and ``[renewal]`` (:class:`~tibpm.engine.terms.renewal.BondRenewal`:
bonds past a strain or turn limit break and re-form stress-free between the present
neighbours; ``capacity`` × the bond count slots), recorded with the network's coordination,
fabric ⟨m_z m_z⟩ and Σ|d|³ against time.
"""

from __future__ import annotations

import time
from types import SimpleNamespace

import numpy as np

from tibpm.scenes import build as common
from tibpm.scenes import cup as process
from tibpm.scenes import kernel_material
from tibpm.scenes.runner import SceneRunner
from tibpm.laws.params import plain
from tibpm.scenes.schema import Scene, SceneError, Spec

NAME = "squeeze_flow"
RUN_SCHEMA = {
    "material": Spec("str", "what carries the material: 'kernel_stress' (the particles' own "
                            "stress on their present neighbours, [kernel_stress]) or 'bonds' "
                            "(the bonded network, with [volumetric] and [renewal])",
                     choices=("kernel_stress", "bonds")),
    "plate_speed": Spec("float", "speed of the top plate, downward", "m/s", gt=0),
    "final_gap_ratio": Spec("float", "gap at the end over the starting gap h/h₀", gt=0, lt=1),
    "mass_scaling": Spec("float", "mass scaling S of the whole run (1: real density)", ge=1),
    "retessellate_strain": Spec("float", "Hencky strain between rebuilds of the [volumetric] "
                                         "nodal term's tetrahedra (the flowing nodal volume; "
                                         "0: the tetrahedra of rest throughout)", ge=0),
    "volumetric_reference_omega": Spec("float", "ω at which the law's |G*| is the modulus a "
                                                "[volumetric] poisson_ratio is taken against "
                                                "(0: v/h₀)", "rad/s", ge=0),
    "wall_modulus": Spec("float", "Young's modulus E of the plates and of the particles' "
                                  "contact with them (Hertz; stiffer: less contact "
                                  "compliance, smaller Δt); 0: derived, max(1e6 Pa, 20 × the "
                                  "bond law's glassy modulus)", "Pa", ge=0),
    **{key: process.CUP_SCHEMA[key] for key in ("wall_friction", "wall_restitution",
                                                "samples")},
}
#: the floor of derived plates (run.wall_modulus = 0), Pa: the packaged squeeze's 1e6 Pa
WALL_MODULUS_FLOOR = 1.0e6
DEFAULTS = common.packaged_defaults(NAME)
#: the gap ratios h/h₀ at which the record's summary states the apparent viscosity
SUMMARY_GAPS = (0.9, 0.7, 0.5, 0.4)


def check(scene: Scene):
    """A cubic, fcc or random packing without periodic axes or process sections, no gravity,
    a Maxwell law given as material moduli."""
    process.check_cup(scene, allowed=("contacts", "renewal"))
    g = scene.sections.get("gravity", {}).get("g")
    if g is not None:
        raise SceneError(f"[gravity] g = {g}: the squeeze comparison runs without gravity (its "
                         "weight would add to the plate force)")
    renewal = scene.sections.get("renewal") or {}
    contacts = scene.sections.get("contacts") or {}
    if renewal and "model" in contacts and contacts.get("exclude_bonded", True):
        raise SceneError(f"[contacts] {contacts!r} with [renewal]: set contacts.exclude_bonded "
                         "= false (the bonded pairs change as bonds renew; the contacts then act "
                         "between every pair)")
    law = scene["law"]
    if material_arms(scene) is None or law.get("moduli", "bond") != "material":
        raise SceneError(f"law.name = {scene.law_name!r}, law.moduli = "
                         f"{law.get('moduli', 'bond')!r}: the squeeze predictions need a law "
                         "with Maxwell arms given as material moduli (law.moduli = 'material')")
    if kernel_material.given(scene):
        check_kernel(scene)
        return
    vol = scene.sections.get("volumetric") or {}
    kind = vol.get("kind", "nodal") if vol else None
    if scene["run"]["retessellate_strain"] > 0 and (kind != "nodal"
                                                    or scene.sections.get("volumetric_law")):
        raise SceneError(f"run.retessellate_strain = {scene['run']['retessellate_strain']:g}: "
                         "rebuilds the tetrahedra of a [volumetric] kind = 'nodal' term with an "
                         f"elastic K (got [volumetric] {vol or 'absent'}); set it to 0 or "
                         "give that section")


def check_kernel(scene: Scene):
    """run.material = 'kernel_stress': frictionless plates (its mirror planes), and none of
    the bonded network's settings beyond the packaged ones (they would be ignored)."""
    run_cfg = scene["run"]
    if run_cfg["wall_friction"] > 0:
        raise SceneError(f"run.wall_friction = {run_cfg['wall_friction']:g} with run.material "
                         "= 'kernel_stress': its plates are frictionless mirror planes; set 0 "
                         "(or run.material = 'bonds')")
    for section, keys in (("volumetric", scene.sections.get("volumetric") or {}),
                          ("run", {"retessellate_strain": run_cfg["retessellate_strain"]})):
        for key, value in keys.items():
            if value != DEFAULTS.get(section, {}).get(key):
                raise SceneError(f"{section}.{key} = {plain(value)!r} with run.material = "
                                 "'kernel_stress': a setting of the bonded network "
                                 "(run.material = 'bonds'); the kernel stress takes its K "
                                 "from [kernel_stress]")


def material_arms(scene: Scene) -> dict | None:
    """The scene's law as the scene gives it (the material's), as generalized Maxwell arms
    ``{"k", "mu", "k_e"}`` (Pa, Pa·s), or None for a law that is not one."""
    from tibpm.laws import make_law

    return make_law(scene.law_name, scene.law_params).as_maxwell_arms()


def material_moduli(scene: Scene) -> tuple[np.ndarray, np.ndarray, float]:
    """(k (N,) Pa, μ (N,) Pa·s, k_e Pa): the material's Maxwell arms as the scene gives them."""
    p = material_arms(scene)
    return (np.atleast_1d(np.asarray(p["k"], float)), np.atleast_1d(np.asarray(p["mu"], float)),
            float(p.get("k_e", 0.0)))


def plates(lo, hi, run: dict):
    """(walls, index): the fixed bottom plane at z = lo_z ("bottom") and the top plate at
    z = hi_z facing down ("plate"), moving down at run.plate_speed (``run`` resolved,
    :func:`tibpm.scenes.cup.resolved_run`)."""
    from tibpm.engine import Motion, Wall

    material = process.wall_material(run)
    walls = [Wall("plane", (0.0, 0.0, float(lo[2])), (0, 0, 1), material=material),
             Wall("plane", (0.0, 0.0, float(hi[2])), (0, 0, -1), material=material,
                  motion=Motion(velocity=(0.0, 0.0, -run["plate_speed"])))]
    return walls, {"bottom": 0, "plate": 1}


def reference_modulus(scene: Scene, law) -> float:
    """|G*_law(ω)| (Pa) at ω = run.volumetric_reference_omega, or v/h₀ where that is 0: the
    modulus a [volumetric] poisson_ratio is taken against."""
    x, r, _ = common.make_packing(scene)
    h0 = float((x[:, 2] + r).max() - (x[:, 2] - r).min())
    omega = scene["run"]["volumetric_reference_omega"] or scene["run"]["plate_speed"] / h0
    return float(abs(complex(law.complex_modulus(omega))))


def volume_term(scene: Scene, law, h0: float):
    """(term, info): the scene's [volumetric] term (:func:`tibpm.scenes.cup.cup_volumetric`);
    with run.retessellate_strain > 0 the nodal one made flowing, its tetrahedra rebuilt every
    that Hencky strain at the final (highest) rate v/h_end, at the scene's Δt."""
    from tibpm.engine.terms import FlowingNodalVolume

    term, info = process.cup_volumetric(scene, reference_modulus(scene, law))
    strain = scene["run"]["retessellate_strain"]
    if term is None or strain <= 0:
        return term, info
    x, r, _ = common.make_packing(scene)
    return (FlowingNodalVolume(term.bulk_modulus, shell=float(np.mean(r))),
            {**info, "retessellate_strain": strain})


def renewal_term(scene: Scene, system, every: int | None):
    """(term, system with its spare bond slots) of the scene's [renewal], or (None, system):
    :class:`~tibpm.engine.terms.renewal.BondRenewal` with renewal.every (default ``every``,
    else 20) and renewal.lambda (default bonds.lambda), ``capacity`` × the bond count slots."""
    from tibpm.engine.terms.renewal import BondRenewal, with_spare_bonds

    keys = scene.sections.get("renewal") or {}
    if "stretch" not in keys:
        if keys:
            raise SceneError(f"[renewal] {keys!r}: give renewal.stretch to switch bond renewal "
                             "on")
        return None, system
    b = scene["bonds"]
    spare = int(np.ceil((keys.get("capacity", 1.5) - 1.0) * system.n_bonds))
    term = BondRenewal(keys["stretch"], keys.get("compression"), keys.get("turn"),
                       keys.get("every", every or 20), keys.get("lambda", b["lambda"]),
                       b.get("radius_mode", "area_matched"), b.get("radius_fraction", 1.0),
                       active=system.n_bonds,
                       break_beyond_reach=keys.get("break_beyond_reach", False))
    return term, with_spare_bonds(system, spare)


def renewal_dt_system(scene: Scene, system):
    """The system whose stable Δt the run takes: with [renewal] and area-matched bonds, every
    bond at the longest length renewal keeps (:func:`~tibpm.engine.terms.renewal.longest_bonds`),
    else ``system``."""
    from tibpm.engine.terms.renewal import longest_bonds

    keys, b = scene.sections.get("renewal") or {}, scene["bonds"]
    if "stretch" not in keys or b.get("radius_mode", "area_matched") != "area_matched":
        return system
    return longest_bonds(system, keys.get("lambda", b["lambda"]), keys["stretch"])


def contact_terms(scene: Scene) -> list:
    """The scene's [contacts] term (with [contact_material]) as a list, empty without it."""
    return common.process_terms({k: scene.sections[k] for k in ("contacts", "contact_material")
                                 if k in scene.sections})


def contacts_dt(terms, system, mass_scale: float) -> float:
    """The contacts' stable Δt (s) at masses × ``mass_scale`` (inf without contacts)."""
    shim = SimpleNamespace(system=system, mass=system.mass * mass_scale)
    return min((t.stable_dt(shim) for t in terms), default=float("inf"))


def rebuild_interval(strain: float, v: float, h_end: float, dt: float) -> int:
    """Steps (≥ 1) of Hencky strain ``strain`` at the rate v/h_end (1/s) and Δt (s)."""
    return max(1, int(strain * h_end / (v * dt)))


def describe_terms(scene: Scene) -> list[str]:
    from tibpm.engine.catalog import compiled_terms

    plan = plan_squeeze(scene)
    f = common.bond_flags(scene)
    return compiled_terms(plan.law, f["alpha"], f["tangential"], f["moments"], (), plan.terms,
                          bonds=plan.system.n_bonds > 0)


def plan_squeeze(scene: Scene) -> SimpleNamespace:
    """Everything of the squeeze but the simulation (no Taichi): the sample, its law, the plates
    and their index, the terms (the flowing term's rebuild interval set), Δt and Δt_crit (s),
    the step count, h₀ (m), v (m/s), the volume term's record figures; with [kernel_stress]
    :func:`plan_kernel_squeeze`."""
    if kernel_material.given(scene):
        return plan_kernel_squeeze(scene)
    run_cfg = scene["run"]
    system, law, lo, hi = process.build_sample(scene)
    if not any(n.startswith("the walls' E") for n in scene.notes):
        process.note_wall_modulus(scene, law, WALL_MODULUS_FLOOR)
    wall_run = process.resolved_run(run_cfg, law, WALL_MODULUS_FLOOR)
    walls, index = plates(lo, hi, wall_run)
    wall_term = process.walls_term(walls, wall_run)
    h0, v = float(hi[2] - lo[2]), run_cfg["plate_speed"]
    volumetric, vol_info = volume_term(scene, law, h0)
    restoring = volumetric.linear_restoring(system) if volumetric else None
    dt, crit = process.time_step(scene, renewal_dt_system(scene, system), law, wall_term,
                                 run_cfg["mass_scaling"], restoring)
    contacts = contact_terms(scene)
    crit = min(crit, contacts_dt(contacts, system, run_cfg["mass_scaling"]))
    dt = min(dt, scene["time"]["safety_factor"] * crit)
    duration = (1.0 - run_cfg["final_gap_ratio"]) * h0 / v
    n_steps = max(1, int(np.ceil(duration / dt)))
    dt = duration / n_steps
    every = None
    if "retessellate_strain" in vol_info:
        volumetric.every = every = rebuild_interval(vol_info["retessellate_strain"], v,
                                                    run_cfg["final_gap_ratio"] * h0, dt)
        vol_info["retessellate_every_steps"] = volumetric.every
    renewal, slots = renewal_term(scene, system, every)
    terms = [wall_term] + ([volumetric] if volumetric else []) + contacts
    return SimpleNamespace(system=system, slots=slots, law=law, index=index,
                           plate_forces=lambda s: wall_term.record(s)["wall_force"][0],
                           wall_term=wall_term, volumetric=volumetric, vol_info=vol_info,
                           renewal=renewal, terms=terms + ([renewal] if renewal else []),
                           dt=dt, crit=crit, n_steps=n_steps, h0=h0, v=v,
                           walls=process.wall_attrs(run_cfg, law, WALL_MODULUS_FLOOR))


def plan_kernel_squeeze(scene: Scene) -> SimpleNamespace:
    """:func:`plan_squeeze` of a material carried by the kernel stress (no bonds): the plates
    are the term's mirror planes at the packing box's z faces (the material reaches them),
    Δt the safety factor × the term's stable step."""
    from tibpm.engine import Motion

    run_cfg = scene["run"]
    x, r, box = common.make_packing(scene)
    system = kernel_material.unbonded(common.make_system(scene, x, r, box))
    lo, hi = np.asarray(box, float)
    h0, v = float(hi[2] - lo[2]), run_cfg["plate_speed"]
    mirrors = [((0.0, 0.0, lo[2]), (0.0, 0.0, 1.0), None),
               ((0.0, 0.0, hi[2]), (0.0, 0.0, -1.0), Motion(velocity=(0.0, 0.0, -v)))]
    omega = run_cfg["volumetric_reference_omega"] or v / h0
    term, info = kernel_material.term(scene, system, box, omega, mirrors)
    crit = kernel_material.stable_dt(term, system, run_cfg["mass_scaling"])
    duration = (1.0 - run_cfg["final_gap_ratio"]) * h0 / v
    n_steps = max(1, int(np.ceil(duration / (scene["time"]["safety_factor"] * crit))))
    return SimpleNamespace(system=system, slots=system, law=common.scene_bond_law(scene),
                           index={"bottom": 0, "plate": 1},
                           plate_forces=lambda s: term.record(s)["mirror_force"][0],
                           wall_term=None, volumetric=None, vol_info=info, renewal=None,
                           kernel=term, terms=[term], dt=duration / n_steps, crit=crit,
                           n_steps=n_steps, h0=h0, v=v, walls={"plates": "mirror planes"})


def build_squeeze(scene: Scene) -> SimpleNamespace:
    """The squeeze's parts (:func:`plan_squeeze`) and its simulation; ``figures`` the record's
    geometry and run figures."""
    from tibpm.engine import Simulation
    from tibpm.mechanics.flowing_volumes import shelled_hull_volume

    p = plan_squeeze(scene)
    system, s = p.system, scene["run"]["mass_scaling"]
    sim = Simulation(p.slots, p.law, p.dt, terms=p.terms, **common.bond_flags(scene))
    if s != 1.0:
        sim.set_masses(system.mass * s, system.inertia * s)
    r_mean = float(system.radius.mean())
    figures = dict(h0=p.h0, v=p.v, dt=p.dt, crit=p.crit, steps=p.n_steps, scaling=s,
                   r_mean=r_mean, volume0=shelled_hull_volume(system.position, r_mean),
                   n=system.n_particles, nb=system.n_bonds, volumetric=p.vol_info,
                   walls=p.walls)
    if p.volumetric is not None and hasattr(p.volumetric, "rebuilds"):
        figures["volume_term"] = p.volumetric
    if p.renewal is not None:
        figures.update(renewal=p.renewal, bond_slots=p.slots.n_bonds)
    if getattr(p, "kernel", None) is not None:
        # the material's volume: its particles' shares of the packing box
        figures.update(kernel=p.kernel, volume0=float(np.sum(p.kernel.v0_host)))
    return SimpleNamespace(system=system, law=p.law, index=p.index, wall_term=p.wall_term,
                           plate_forces=p.plate_forces, sim=sim, volumetric=p.volumetric,
                           renewal=p.renewal, figures=figures)


def sample_row(rows: dict, squeeze: SimpleNamespace, s):
    """Append one sample of the simulation ``s`` to ``rows``."""
    from scipy.spatial import ConvexHull

    from tibpm.mechanics.flowing_volumes import shelled_hull_volume
    from tibpm.mechanics.squeeze_theory import shelled_footprint_radius

    forces = squeeze.plate_forces(s)
    x = s.x.to_numpy()
    g = squeeze.figures
    if not np.all(np.isfinite(x)):   # the stability check names it; the rows stay whole
        return
    row = {"time": s.time, "gap": g["h0"] - g["v"] * s.time,
           "plate_force": float(forces[squeeze.index["plate"], 2]),
           "bottom_force": -float(forces[squeeze.index["bottom"], 2]),
           "volume": shelled_hull_volume(x, g["r_mean"]),
           "radius": shelled_footprint_radius(x, g["r_mean"]),
           "centre_hull_volume": ConvexHull(x).volume}
    kernel = squeeze.figures.get("kernel")
    if kernel is not None:
        row["kernel_volume"] = float(np.sum(kernel.v0_host * kernel.volume_ratio()))
    if squeeze.renewal is not None:
        n = squeeze.renewal.structure(s)
        row.update(coordination=n["coordination"], fabric_zz=float(n["fabric"][2, 2]),
                   bond_cube_sum=n["cube_sum"], renewal_broken=squeeze.renewal.broken,
                   closest_approach=n["closest"])
    for key, value in row.items():
        rows[key].append(value)


def run(scene: Scene, out_dir, progress: bool = True, checkpoints=None):
    """Squeeze to the final gap; write ``OUT/NAME.nc`` and return its path. A run stopped
    early keeps its record, marked partial. checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (checkpoints in the squeeze, with the
    rows so far; its ``resumed`` state is where the run goes on from)."""
    from tibpm.io.record import KeptRecord, record_path
    from tibpm.scenes.checkpoints import phase_runner

    t_start = time.perf_counter()
    squeeze = build_squeeze(scene)
    n = squeeze.figures["steps"]
    rows = {k: [] for k in ("time", "gap", "plate_force", "bottom_force", "volume", "radius",
                            "centre_hull_volume", "kernel_volume") + STRUCTURE_ROWS}
    reporter = common.Progress(n, progress)

    def dataset(status):
        wall = time.perf_counter() - t_start
        return make_record(scene, squeeze.law, rows, status, wall, squeeze.figures)

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        sim = squeeze.sim
        sample_row(rows, squeeze, sim)
        t_steps = time.perf_counter()
        phase_runner(checkpoints, rows)("squeeze", sim, n, max(1, n // scene["run"]["samples"]),
                                        lambda s: sample_row(rows, squeeze, s),
                                        squeeze.figures["crit"])
        squeeze.figures["step_seconds"] = (time.perf_counter() - t_steps) / n
        reporter.advance(n, f"squeeze: {squeeze.figures['n']} particles, "
                            f"{squeeze.figures['nb']} bonds, {n} steps of "
                            f"{squeeze.figures['dt']:.3g} s")
    if checkpoints is not None:
        checkpoints.finished()
    return kept.path


#: the renewed network's structure against time, recorded with [renewal]: (name, units, words)
STRUCTURE = (("coordination", "1", "mean intact bonds per particle 2B/N"),
             ("fabric_zz", "1", "zz component of the bond-orientation tensor <m m> of the intact "
                                "bonds (1/3: isotropic; a cubic lattice at rest 1/3)"),
             ("bond_cube_sum", "m3", "sum of the intact bonds' cubed lengths (with area-matched "
                                     "bonds the network's viscosity scales with it)"),
             ("renewal_broken", "1", "bonds broken by renewal so far"),
             ("closest_approach", "1", "smallest centre distance over r_i + r_j of the nearest "
                                       "neighbours (below 1: overlapping; 0: passed through)"))
STRUCTURE_ROWS = tuple(name for name, _, _ in STRUCTURE)


def predictions(scene: Scene, t, h, g: dict) -> dict:
    """The exact plate forces (N) at the sampled times t (s) and gaps h (m) for the measured V₀:
    Newtonian (η₀ = Σμ_i), Lodge, and linear (ν = 1/2)."""
    from tibpm.mechanics import squeeze_theory as sq

    k, mu, k_e = material_moduli(scene)
    v0 = g["volume0"]
    return {"newtonian": sq.newtonian_force(float(mu.sum()), g["v"], v0, h),
            "lodge": sq.plate_force(sq.lodge_stress(k, mu, k_e, g["h0"], g["v"], t), v0, h),
            "linear": sq.plate_force(sq.linear_stress(k, mu, k_e, g["h0"], g["v"], t), v0, h)}


def make_record(scene, law, rows, status, wall, g):
    """The record: the sampled series, the predictions beside them and the summary."""
    from tibpm.io.record import RecordBuilder
    from tibpm.mechanics.squeeze_theory import apparent_viscosity

    t, h = np.asarray(rows["time"], float), np.asarray(rows["gap"], float)
    force, volume = np.asarray(rows["plate_force"], float), np.asarray(rows["volume"], float)
    pred = predictions(scene, t, h, g) if len(t) else {k: t for k in ("newtonian", "lodge",
                                                                       "linear")}
    record = RecordBuilder(scene, law)
    record.add("gap", "time", h, "m", "plate gap h = h₀ − v t")
    record.add("plate_force", "time", force, "N",
               "force of the sample on the top plate along z (up: compression)")
    record.add("bottom_force", "time", rows["bottom_force"], "N",
               "force of the sample on the bottom plate, downward positive")
    record.add("volume", "time", volume, "m3", "sample volume: the convex hull of the particle "
               "centres dilated by their mean radius (Steiner's formula)")
    record.add("centre_hull_volume", "time", rows["centre_hull_volume"], "m3",
               "volume of the convex hull of the particle centres (what the nodal-volume "
               "term's tetrahedra tile)")
    if rows["kernel_volume"]:
        record.add("kernel_volume", "time", rows["kernel_volume"], "m3", "the material's "
                   "volume Σ V0_i J_i of the kernel stress (each particle's share of the box at "
                   "rest times its volume ratio, carried by dJ/dt = J tr L)")
    record.add("radius", "time", rows["radius"], "m", "√(A/π), A the x–y footprint of the "
               "centres' convex hull dilated by their mean radius")
    record.add("apparent_viscosity", "time", apparent_viscosity(force, g["v"], g["volume0"], h),
               "Pa s", "F h²/(3 v V₀)")
    for key, words in (("newtonian", "incompressible Newtonian fluid of η₀ = Σμ_i: 3η₀ v V₀/h²"),
                       ("lodge", "multi-mode Lodge (upper-convected Maxwell) fluid of the "
                                 "material moduli, neo-Hookean k_e: σ V₀/h"),
                       ("linear", "small-strain linear prediction ∫3G(t − s) ε̇ ds × V₀/h, "
                                  "ε = v t/h₀")):
        record.add(f"plate_force_{key}", "time", pred[key], "N", words)
    for name, units, words in STRUCTURE:
        if rows[name]:
            record.add(name, "time", np.asarray(rows[name], float)[:len(t)], units, words)
    held = np.asarray(rows["kernel_volume"], float) if rows["kernel_volume"] else volume
    record.add_scalars(summary(t, h, force, held, pred, g))
    record.add_coord("time", t, "s", "time")
    return record.dataset(status, wall, **record_attrs(g))


def summary(t, h, force, volume, pred, g) -> dict:
    """The apparent viscosity F h²/(3 v V₀) measured and of the Lodge fluid at the gap ratios
    :data:`SUMMARY_GAPS` (nan where not reached), and the volume's largest deviation from V₀."""
    from tibpm.mechanics.squeeze_theory import apparent_viscosity

    out = {}
    ratio = h / g["h0"] if len(h) else h
    for r in SUMMARY_GAPS:
        tag = f"{round(r * 100):d}"
        reached = len(ratio) > 1 and ratio[-1] <= r + 1e-9
        for name, f in (("", force), ("_lodge", pred["lodge"])):
            value = float(np.interp(-r, -ratio, apparent_viscosity(f, g["v"], g["volume0"], h))
                          ) if reached else float("nan")
            out[f"apparent_viscosity{name}_at_{tag}"] = (
                value, "Pa s", f"F h²/(3 v V₀) at h/h₀ = {r:g}" + (" (Lodge)" if name else ""))
    dev = float(np.max(np.abs(volume / g["volume0"] - 1.0))) if len(volume) else float("nan")
    out["volume_deviation_max"] = (dev, "1", "largest |V/V₀ − 1| over the run (V: kernel_volume "
                                             "where recorded, else volume)")
    return out


def record_attrs(g: dict) -> dict:
    term = g.get("volume_term")
    rebuilds = ({} if term is None else
                dict(tetrahedra_rebuilds=term.rebuilds,
                     tetrahedra_rebuild_seconds=term.rebuild_seconds))
    renewal = g.get("renewal")
    if renewal is not None:
        rebuilds.update(renewals=renewal.renewals, renewal_seconds=renewal.renewal_seconds,
                        renewal_formed=renewal.formed, renewal_short=renewal.short,
                        renewal_dropped=int(renewal.dropped[None]),
                        renewal_every_steps=renewal.every, bond_slots=g["bond_slots"])
    return dict(**rebuilds, particles=g["n"], bonds=g["nb"], initial_gap_m=g["h0"], plate_speed_m_s=g["v"],
                initial_volume_m3=g["volume0"], time_step_s=g["dt"],
                critical_time_step_s=g["crit"], steps=g["steps"], mass_scaling=g["scaling"],
                seconds_per_step=g.get("step_seconds", float("nan")), **g["walls"],
                **g["volumetric"])


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"checkpoints"})
