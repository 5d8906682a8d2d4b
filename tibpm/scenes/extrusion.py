"""Scene ``extrusion``: a plate presses bonded material in a closed cup, then holds.

The material (height h_mat, m) fills the closed cup of :mod:`tibpm.scenes.cup` (bottom and four
side planes, frictionless by default). The plate, a wall, moves down at ``run.plate_speed``
v_plate (m/s) for ``run.compress_time`` t_c (s), then holds for ``run.hold_time`` (s); it only
pushes, so it lifts off (phase 2) if the material lets go (``run.retract_speed`` > 0, m/s, moves
it up during the hold). ``run.orifice`` > 0 (m) opens a slot along y through the bottom; the
prediction columns are then only the closed cup's reference.

Recorded against time (s): the plate stress σ = F_z/A (Pa, compression positive, A the cup's
cross-section), the imposed bond strain ε = −u_plate/H (H = h_mat − 2r, m, between the top and
bottom layer centres; ε̇ = v_plate/H, 1/s), the measured strain of those layers, and beside them
the exact linear-viscoelastic prediction of uniaxial strain (every point of a frictionless
closed cup): σ(t) = M × Boltzmann(G_law, ε(t)) + K_c ε(t), M the network's uniaxial-strain
factor (:mod:`tibpm.mechanics.linear_prediction`), K_c a [volumetric] term's confined share (Pa,
:func:`tibpm.scenes.cup.confined_term_modulus`; 0 without one). Phase viscosities (Pa·s):
:func:`phase_summary`. The compression runs at the real density, ``run.hold_mass_scaling``
scales the masses of the hold only (``run.compress_mass_scaling`` those of the compression).
Keys and record variables: docs/process_scenes.md; measured deviations: results/process.md.

``run.material = "kernel_stress"``: the material carried by the kernel stress
(:mod:`tibpm.scenes.kernel_material`, no bonds) in the same cup (:func:`plan_kernel_press`).
With an orifice the record adds the mass balance (:func:`balance_series`,
:func:`balance_summary`): the extrudate's volume flow ṁ/ρ₀ against the piston's swept rate
A_p v_p and the barrel's bulk density over ``run.balance_window``; results/extrusion_die.md.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np
from pathlib import Path

from tibpm.scenes.schema import Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes import cup as process
from tibpm.scenes import kernel_material
from tibpm.scenes.runner import SceneRunner
from tibpm.laws.params import plain

NAME = "extrusion"
RUN_SCHEMA = {
    "material": Spec("str", "what carries the material: 'bonds' (the bonded network, with "
                            "[volumetric] and break_strain) or 'kernel_stress' (the particles' "
                            "own stress on their present neighbours, [kernel_stress]; no bonds)",
                     choices=("bonds", "kernel_stress")),
    "wall_mirrors": Spec("bool", "run.material = 'kernel_stress': the four side walls are "
                                 "also the kernel term's mirror planes (frictionless; the "
                                 "particles along them see their images, so the material "
                                 "reaches the wall; false: the Hertz walls alone)"),
    "plate_speed": Spec("float", "plate speed during compression", "m/s", gt=0),
    "compress_time": Spec("float", "duration of the compression phase", "s", gt=0),
    "hold_time": Spec("float", "duration of the hold (relaxation) phase", "s", ge=0),
    "hold_mass_scaling": Spec("float", "mass scaling S of the hold phase (1: real density)",
                              ge=1),
    "compress_mass_scaling": Spec("float", "mass scaling S of the compression phase (1: real "
                                           "density)", ge=1),
    "balance_window": Spec("floats", "window [t₀, t₁] of the mass balance (with an orifice), "
                                     "fractions of the compression time", ge=0, le=1, length=2),
    "retract_speed": Spec("float", "plate speed upward during the hold (0: the plate holds "
                                   "still; > 0 it retracts and the material, unable to follow, "
                                   "lets go: phase 2)", "m/s", ge=0),
    "break_strain": Spec("float", "bond breakage at this normal strain (0: unbreakable)",
                         ge=0),
    "orifice": Spec("float", "width of the outlet, a slot along y through the middle of the "
                             "bottom (0: the closed cup; with an outlet the prediction "
                             "columns do not apply)", "m", ge=0),
    **process.CUP_SCHEMA,
}
DEFAULTS = common.packaged_defaults(NAME)
PHASES = ("compression", "hold", "lifted off")


def check(scene: Scene):
    process.check_cup(scene)
    common.refuse_gravity(scene, "the extrusion comparison runs without gravity (its weight "
                                 "would pre-stress the sample against the prediction)")
    run = scene["run"]
    x, r, _ = common.make_packing(scene)
    travel = run["plate_speed"] * run["compress_time"]
    height = float(x[:, 2].max() - x[:, 2].min())
    if not travel < 0.5 * height:
        raise SceneError(f"run.plate_speed × run.compress_time = {travel:g} m: at most half "
                         f"the bonded height {height:g} m")
    w = run["balance_window"]
    if not w[0] < w[1]:
        raise SceneError(f"run.balance_window = {w}: expected t₀ < t₁")
    if kernel_material.given(scene):
        check_kernel(scene)
        return
    if run["wall_mirrors"]:
        raise SceneError("run.wall_mirrors = true with run.material = 'bonds': the mirror "
                         "planes are the kernel stress's (run.material = 'kernel_stress')")
    common.check_scene_networks(scene)
    process.check_walls(scene, lambda system, modulus: modulus * travel / height, end_walls=2,
                       reference_modulus=lambda law: reference_modulus(scene, law),
                       ramp=(run["plate_speed"], run["compress_time"]
                             * np.arange(1, run["samples"] + 1) / run["samples"]))


def check_kernel(scene: Scene):
    """run.material = 'kernel_stress': none of the bonded network's settings (breakage, a
    [volumetric] term: the kernel stress holds the volume itself), naming the key; the
    derived walls' E noted."""
    run_cfg = scene["run"]
    if run_cfg["break_strain"] > 0:
        raise SceneError(f"run.break_strain = {run_cfg['break_strain']:g} with run.material = "
                         "'kernel_stress': the kernel material has no bonds to break; set 0 "
                         "(or run.material = 'bonds')")
    for key, value in (scene.sections.get("volumetric") or {}).items():
        raise SceneError(f"volumetric.{key} = {plain(value)!r} with run.material = "
                         "'kernel_stress': a setting of the bonded network (run.material = "
                         "'bonds'); the kernel stress takes its K from [kernel_stress]")
    if run_cfg["wall_mirrors"] and run_cfg["wall_friction"] > 0:
        raise SceneError(f"run.wall_friction = {run_cfg['wall_friction']:g} with "
                         "run.wall_mirrors = true: the mirror planes are frictionless; set 0 "
                         "(or run.wall_mirrors = false)")
    process.note_wall_modulus(scene, kernel_material_law(scene))


def kernel_material_law(scene: Scene):
    """The scene's law as the scene gives it (the material's moduli): the kernel material's
    arms, and the law its closed-cup prediction takes."""
    from tibpm.laws import make_law

    return make_law(scene.law_name, scene.law_params, scene["law"].get("integrator", "auto"))


def describe_terms(scene: Scene) -> list[str]:
    if kernel_material.given(scene):
        from tibpm.engine.catalog import compiled_terms

        plan = plan_kernel_press(scene)
        f = common.bond_flags(scene)
        return compiled_terms(plan.law, f["alpha"], f["tangential"], f["moments"], (),
                              plan.terms, bonds=False)
    term, _ = process.cup_volumetric(scene, reference_modulus(scene, common.scene_bond_law(scene)))
    return process.cup_describe_terms(scene, True, [breakage_term(scene["run"]), term],
                                   orifice=scene["run"]["orifice"])


def reference_modulus(scene: Scene, law) -> float:
    """|G*_law(ω)| (Pa) at the source's ω = 2π v_plate/h_mat: the modulus a [volumetric]
    poisson_ratio target is taken against (K = r × this)."""
    x, r, _ = common.make_packing(scene)
    h_mat = float((x[:, 2] + r).max() - (x[:, 2] - r).min())
    return float(abs(complex(law.complex_modulus(2 * math.pi * scene["run"]["plate_speed"]
                                                 / h_mat))))


def breakage_term(run):
    from tibpm.engine import BondBreakage

    return BondBreakage(strain=run["break_strain"]) if run["break_strain"] > 0 else None


def plate_motion(v: float, t_c: float, t_h: float, v_up: float):
    """The plate's displacement table (m): down at ``v`` (m/s) for ``t_c`` (s), then held, or
    with ``v_up`` > 0 (m/s) moving up at that speed for the hold ``t_h`` (s)."""
    from tibpm.engine import Motion

    times, values = [0.0, t_c], [(0.0, 0.0, 0.0), (0.0, 0.0, -v * t_c)]
    if v_up > 0 and t_h > 0:
        times.append(t_c + t_h)
        values.append((0.0, 0.0, -v * t_c + v_up * t_h))
    return Motion(table_times=tuple(times), table_values=tuple(values))


def lowest_eigenfrequency(law, factor, density, height, mass_scale, t_load,
                          bulk: float = 0.0) -> float:
    """ω₁ ≈ (π/2H)√((M|G*(1/t)| + K_c)/(ρS)) (rad/s): the fixed–free compression mode of the
    column (K_c: a volumetric term's confined share, Pa)."""
    g = abs(complex(law.complex_modulus(1.0 / t_load)))
    return math.pi / (2 * height) * math.sqrt((factor * g + bulk) / (density * mass_scale))


def build_press(scene: Scene, out_dir) -> SimpleNamespace:
    """The extrusion's parts: the sample and its law, the plate's motion, the cup's walls and
    the other terms (:func:`plan_bonded_press` or, run.material = 'kernel_stress',
    :func:`plan_kernel_press`), both phases' time steps (s) and step counts, the simulation
    (masses × run.compress_mass_scaling) and the snapshots; ``figures``, the record's geometry
    and run figures (see :func:`make_record`)."""
    from tibpm.engine import Simulation

    run_cfg = scene["run"]
    p = plan_kernel_press(scene) if kernel_material.given(scene) else plan_bonded_press(scene)
    system, g = p.system, p.figures
    t_c, t_h = run_cfg["compress_time"], run_cfg["hold_time"]
    (dt_c, crit_c), (dt_h, crit_h) = p.steps
    n_c = max(1, int(round(t_c / dt_c)))
    dt_c = t_c / n_c
    n_h = int(round(t_h / dt_h)) if t_h > 0 else 0
    s_c = run_cfg["compress_mass_scaling"]
    sim = Simulation(system, p.law, dt_c, terms=p.terms, **common.bond_flags(scene))
    if s_c != 1.0:
        sim.set_masses(system.mass * s_c, system.inertia * s_c)
    snaps = process.Snapshots(process.snapshot_times(t_c + n_h * dt_h, run_cfg["snapshots"],
                                                     [t_c]),
                              system.position, system.radius, system.bond_i, system.bond_j,
                              (Path(out_dir) / f"{scene.name}_vtk") if run_cfg["vtk"] else None,
                              scene.name)
    z = system.position[:, 2]
    r_mean = float(system.radius.mean())
    top, bottom = z >= z.max() - r_mean, z <= z.min() + r_mean   # the outer layers
    h_bond = float(z.max() - z.min())
    g.update(v=run_cfg["plate_speed"], t_c=t_c, h_bond=h_bond, dt=(dt_c, dt_h),
             crit=(crit_c, crit_h), steps=(n_c, n_h), scaling=(s_c, run_cfg["hold_mass_scaling"]),
             n=system.n_particles, nb=system.n_bonds, orifice=run_cfg["orifice"],
             v_up=run_cfg["retract_speed"], t_h=n_h * dt_h, hi_z=float(p.hi[2]),
             lo_z=float(p.lo[2]), depth=float(p.hi[1] - p.lo[1]),
             window=tuple(run_cfg["balance_window"]))
    return SimpleNamespace(system=system, law=p.law, lo=p.lo, plate=p.plate, index=p.index,
                           wall_term=p.wall_term, breakage=p.breakage, top=top, bottom=bottom,
                           h_bond=h_bond, sim=sim, snaps=snaps, figures=g)


def plan_bonded_press(scene: Scene) -> SimpleNamespace:
    """The bonded network's press (no Taichi): the sample, its bond law, the plate's motion,
    the cup's walls, breakage and [volumetric] terms, each phase's (Δt, Δt_crit) (s), and the
    record's figures of the material (the uniaxial-strain factor M, K_c, ω₁ per phase)."""
    run_cfg = scene["run"]
    system, law, lo, hi = process.build_sample(scene)
    v, t_c, t_h = run_cfg["plate_speed"], run_cfg["compress_time"], run_cfg["hold_time"]
    plate = plate_motion(v, t_c, t_h, run_cfg["retract_speed"])
    wall_run = process.resolved_run(run_cfg, law)
    walls, index = process.cup_walls(lo, hi, process.wall_material(wall_run), plate,
                                     run_cfg["orifice"])
    wall_term = process.walls_term(walls, wall_run)
    breakage = breakage_term(run_cfg)
    volumetric, vol_info = process.cup_volumetric(scene, reference_modulus(scene, law))
    terms = [wall_term] + ([breakage] if breakage else []) + ([volumetric] if volumetric else [])
    z = system.position[:, 2]
    h_bond, h_mat = float(z.max() - z.min()), float(hi[2] - lo[2])
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    density = float(system.mass.sum() / (area * h_mat))
    factor, _ = process.uniaxial_strain_factor(scene)
    restoring = volumetric.linear_restoring(system) if volumetric else None
    bulk = process.confined_term_modulus(system, restoring, area) if volumetric else 0.0
    scalings = (run_cfg["compress_mass_scaling"], run_cfg["hold_mass_scaling"])
    steps = [process.time_step(scene, system, law, wall_term, s, restoring) for s in scalings]
    omega1 = [lowest_eigenfrequency(law, factor, density, h_bond, s, t, bulk)
              for s, t in zip(scalings, (t_c, max(t_h, t_c)))]
    figures = dict(h_mat=h_mat, area=area, factor=factor, density=density, omega1=omega1,
                   bulk=bulk, volumetric=vol_info, walls=process.wall_attrs(run_cfg, law))
    return SimpleNamespace(system=system, law=law, lo=lo, hi=hi, plate=plate, index=index,
                           wall_term=wall_term, breakage=breakage, terms=terms, steps=steps,
                           figures=figures)


def plan_kernel_press(scene: Scene) -> SimpleNamespace:
    """:func:`plan_bonded_press` of a material carried by the kernel stress: the packing
    without bonds, the [kernel_stress] term (no mirrors: the cup's Hertz walls and the plate
    hold it), each phase's Δt = safety × min(the walls' limit, the term's stable Δt) at its
    mass scaling; the closed-cup prediction of the material law, M = 4/3 (its shear arms) and
    K_c = K. The system's box reaches down as far as the extrudate can (the neighbour grid)."""
    run_cfg = scene["run"]
    x, r, box = common.make_packing(scene)
    system = kernel_material.unbonded(common.make_system(scene, x, r, box))
    law = kernel_material_law(scene)
    lo = (system.position - system.radius[:, None]).min(axis=0)
    hi = (system.position + system.radius[:, None]).max(axis=0)
    v, t_c, t_h = run_cfg["plate_speed"], run_cfg["compress_time"], run_cfg["hold_time"]
    plate = plate_motion(v, t_c, t_h, run_cfg["retract_speed"])
    wall_run = process.resolved_run(run_cfg, law)
    walls, index = process.cup_walls(lo, hi, process.wall_material(wall_run), plate,
                                     run_cfg["orifice"])
    wall_term = process.walls_term(walls, wall_run)
    h_mat = float(hi[2] - lo[2])
    mirrors = side_mirrors(lo, hi) if run_cfg["wall_mirrors"] else ()
    kernel, info = kernel_material.term(scene, system, box, 2 * math.pi * v / h_mat, mirrors)
    info["kernel_mirror_planes"] = "the four side walls" if mirrors else "none"
    system = extrudate_room(system, lo, hi, v * t_c, run_cfg["orifice"], kernel.support)
    scalings = (run_cfg["compress_mass_scaling"], run_cfg["hold_mass_scaling"])
    steps = []
    for s in scalings:
        crit = min(walls_dt(system, wall_term, s), kernel_material.stable_dt(kernel, system, s))
        steps.append((scene["time"]["safety_factor"] * crit, crit))
    density = float(np.mean(system.mass / np.broadcast_to(kernel.reference_volume,
                                                          (system.n_particles,))))
    z = system.position[:, 2]
    omega1 = [lowest_eigenfrequency(law, 4.0 / 3.0, density, float(z.max() - z.min()), s, t,
                                    kernel.bulk_modulus)
              for s, t in zip(scalings, (t_c, max(t_h, t_c)))]
    figures = dict(h_mat=h_mat, area=float((hi[0] - lo[0]) * (hi[1] - lo[1])), factor=4.0 / 3.0,
                   density=density, omega1=omega1, bulk=kernel.bulk_modulus, volumetric={},
                   kernel=info, walls=process.wall_attrs(run_cfg, law))
    return SimpleNamespace(system=system, law=law, lo=lo, hi=hi, plate=plate, index=index,
                           wall_term=wall_term, breakage=None, terms=[wall_term, kernel],
                           steps=steps, figures=figures, kernel=kernel)


def side_mirrors(lo, hi) -> list:
    """The cup's four side walls (x, y faces of the box lo–hi, m) as the kernel term's fixed
    mirror planes (point, inward normal, no motion)."""
    return [((float(lo[0]), 0.0, 0.0), (1.0, 0.0, 0.0), None),
            ((float(hi[0]), 0.0, 0.0), (-1.0, 0.0, 0.0), None),
            ((0.0, float(lo[1]), 0.0), (0.0, 1.0, 0.0), None),
            ((0.0, float(hi[1]), 0.0), (0.0, -1.0, 0.0), None)]


def extrudate_room(system, lo, hi, travel: float, orifice: float, margin: float):
    """``system`` with its box (the neighbour grid's extent) reaching below the bottom by the
    longest extrudate the plate's ``travel`` (m) can push through the slot of width
    ``orifice`` (m; the cup's volume A × travel over the slot's area) plus ``margin`` (m);
    as it is without an orifice."""
    import dataclasses

    if orifice <= 0:
        return system
    length = travel * float(hi[0] - lo[0]) / orifice + margin
    box = np.array(system.box, float)
    box[0, 2] = min(box[0, 2], float(lo[2]) - length)
    return dataclasses.replace(system, box=box)


def walls_dt(system, walls, mass_scale: float) -> float:
    """The walls' contact limit (s) at their largest overlap, masses × ``mass_scale``
    (the lightest particle), as :func:`tibpm.scenes.cup.time_step` takes it."""
    from tibpm.engine.contact_law import contact_omega

    p = int(np.argmin(system.mass))
    r, m = float(system.radius[p]), float(system.mass[p]) * mass_scale
    return min(2.0 / contact_omega(c, walls.model, r, m, walls.max_overlap * r)
               for c in walls.constants)


def run(scene: Scene, out_dir, progress: bool = True, checkpoints=None):
    """Run compression then hold; write ``OUT/NAME.nc`` (and VTK files under
    ``OUT/NAME_vtk/``); return its path. A run stopped early keeps its record, marked partial.
    checkpoints: a :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (checkpoints inside
    each phase, with the rows and snapshots so far; its ``resumed`` state is where the run
    goes on from)."""
    from tibpm.io.record import KeptRecord, record_path

    t_start = time.perf_counter()
    press = build_press(scene, out_dir)
    n_c, n_h = press.figures["steps"]
    rows = {k: [] for k in ("time", "plate_z", "plate_force", "bottom_force", "side_force",
                            "sample_strain", "phase", "broken", "extruded",
                            "extruded_mass", "barrel_mass")}
    reporter = common.Progress(n_c + n_h, progress)

    def dataset(status):
        reporter.reach(press.sim.step_count, f"{press.sim.step_count} of {n_c + n_h} steps")
        return make_record(scene, press.law, rows, press.snaps, status,
                           time.perf_counter() - t_start, press.figures)

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        compress_and_hold(press, rows, scene["run"]["samples"], reporter, checkpoints)
    if checkpoints is not None:
        checkpoints.finished()
    return kept.path


def compress_and_hold(press: SimpleNamespace, rows: dict, samples: int, reporter,
                      checkpoints=None):
    """Run the compression, then the hold (masses scaled, velocities zeroed), appending about
    ``samples`` samples of each phase to ``rows`` (:func:`sample_row`); with ``checkpoints``
    in checkpointed batches (:func:`tibpm.scenes.checkpoints.phase_runner`)."""
    from tibpm.scenes.checkpoints import phase_runner

    sim, system = press.sim, press.system
    (n_c, n_h), (dt_c, dt_h) = press.figures["steps"], press.figures["dt"]
    crit_c, crit_h = press.figures["crit"]
    s_hold = press.figures["scaling"][1]
    def sample(s, phase):
        sample_row(rows, press, s, phase)
        reporter.reach(s.step_count, f"{('compression', 'hold')[phase]}: step {s.step_count} "
                                     f"of {n_c + n_h}", every=0.1)

    sample_row(rows, press, sim, 0)
    every = max(1, n_c // samples)
    run = phase_runner(checkpoints, rows, press.snaps)
    run("compression", sim, n_c, every, lambda s: sample(s, 0), crit_c)
    reporter.reach(n_c, f"compression: {system.n_particles} particles, "
                        f"{system.n_bonds} bonds, {n_c} steps of {dt_c:.3g} s")
    if n_h:
        if s_hold != 1.0:
            sim.set_masses(system.mass * s_hold, system.inertia * s_hold)
            sim.v.from_numpy(np.zeros((system.n_particles, 3)))
        sim.set_dt(dt_h)
        run("hold", sim, n_h, max(1, n_h // samples), lambda s: sample(s, 1), crit_h)
        reporter.reach(n_c + n_h, f"hold: {n_h} steps of {dt_h:.3g} s (masses × {s_hold:g})")


def sample_row(rows: dict, press: SimpleNamespace, s, phase: int):
    """Append one sample of the simulation ``s`` in ``phase`` (0 compression, 1 hold; 2 is
    recorded for a hold sample whose plate has lifted off) to ``rows``, and offer it to the
    snapshots."""
    forces = press.wall_term.record(s)["wall_force"][0]
    index, breakage, h_bond = press.index, press.breakage, press.h_bond
    x = s.x.to_numpy()
    gap = x[press.top, 2].mean() - x[press.bottom, 2].mean()
    rows["time"].append(s.time)
    rows["plate_z"].append(press.plate.displacement(s.time)[2])
    rows["plate_force"].append(forces[index["plate"], 2])
    rows["bottom_force"].append(-float(forces[index["bottom"], 2].sum()))
    rows["side_force"].append(float(np.abs(forces[index["sides"], :2]).sum()))
    out = x[:, 2] < press.lo[2]
    rows["extruded"].append(int(np.sum(out)))
    rows["extruded_mass"].append(float(press.system.mass[out].sum()))
    rows["barrel_mass"].append(float(press.system.mass[~out].sum()))
    rows["sample_strain"].append((h_bond - gap) / h_bond)
    lifted = phase == 1 and forces[index["plate"], 2] <= 0.0
    rows["phase"].append(2 if lifted else phase)
    rows["broken"].append(int(breakage.count[None]) if breakage else 0)
    press.snaps.offer(s, process.broken_mask(breakage, press.system.n_bonds))


def make_record(scene, law, rows, snaps, status, wall, g):
    """The record: time series, predictions beside them, the phase summaries, snapshots.
    ``g``: the figures of :func:`build_press` (geometry in m, m², kg/m³; speeds m/s; times s;
    time steps, step counts, mass scalings and ω₁ (rad/s) per phase)."""
    from tibpm.io.record import RecordBuilder, variable
    from tibpm.mechanics import linear_prediction as pp

    t = np.asarray(rows["time"], float)
    strain = -np.asarray(rows["plate_z"], float) / g["h_bond"]
    stress = np.asarray(rows["plate_force"], float) / g["area"]
    rate = g["v"] / g["h_bond"]
    knots_t, knots_e = pp.compress_hold_knots(rate, g["t_c"])
    if g["v_up"] > 0 and g["t_h"] > 0:   # the retraction: the imposed strain falls again
        knots_t = np.append(knots_t, g["t_c"] + g["t_h"])
        knots_e = np.append(knots_e, knots_e[-1] - g["v_up"] * g["t_h"] / g["h_bond"])
    predicted = pp.stress_history(law, knots_t, knots_e, t, g["factor"], g["bulk"])
    sample_strain = np.asarray(rows["sample_strain"], float)
    keep = np.concatenate([[True], np.diff(t) > 0]) if len(t) else np.zeros(0, bool)
    predicted_sample = (pp.stress_history(law, t[keep], sample_strain[keep], t, g["factor"],
                                          g["bulk"])
                        if keep.sum() >= 1 else np.zeros(0))
    record = RecordBuilder(scene, law)
    record.add("plate_position", "time", rows["plate_z"], "m",
               "plate displacement from its start (negative: down)")
    record.add("plate_force", "time", rows["plate_force"], "N",
               "force of the sample on the plate along z (up: compression)")
    record.add("bottom_force", "time", rows["bottom_force"], "N",
               "force of the sample on the bottom wall, downward positive")
    record.add("side_wall_force", "time", rows["side_force"], "N",
               "sum of |F_x|, |F_y| on the four side walls")
    record.add("stress", "time", stress, "Pa", "plate stress F_z/A, compression positive")
    record.add("strain", "time", strain, "1",
               "imposed bond strain −u_plate/H (H: top to bottom layer centres)")
    record.add("strain_rate", "time", np.gradient(strain, t) if len(t) > 1 else strain, "1/s",
               "imposed strain rate")
    record.add("sample_strain", "time", sample_strain, "1",
               "measured strain: change of the top–bottom layer distance over H")
    record.add("stress_predicted", "time", predicted, "Pa",
               "exact linear-viscoelastic prediction of the imposed history: M × "
               "Boltzmann(G_law) + K_c ε, M the uniaxial-strain factor, K_c the volumetric "
               "term's confined share (0 without one)")
    record.add("stress_predicted_sample", "time", predicted_sample, "Pa",
               "the same prediction for the measured sample strain (piecewise linear between "
               "samples)")
    band = process.prediction_band(scene, lambda lw: pp.stress_history(
        lw, knots_t, knots_e, t, g["factor"], g["bulk"]))
    if band is not None:
        record.add("stress_predicted_low", "time", band[0], "Pa",
                   "low edge of stress_predicted's " + band[2])
        record.add("stress_predicted_high", "time", band[1], "Pa",
                   "high edge of stress_predicted's " + band[2])
    record.add("phase", "time", np.asarray(rows["phase"], np.int32), "1",
               "0 compression, 1 hold, 2 hold with the plate lifted off",
               flag_values=np.array([0, 1, 2], np.int32),
               flag_meanings="compression hold lifted_off")
    record.add("broken_bonds", "time", np.asarray(rows["broken"], np.int32), "1",
               "bonds broken so far")
    record.add("extruded_particles", "time", np.asarray(rows["extruded"], np.int32), "1",
               "particles whose centre is below the bottom (through the outlet)")
    record.add_scalars(phase_summary(law, t, stress, predicted, g, pp))
    if g["orifice"] > 0:
        add_mass_balance(record, law, t, rows, g)
    record.add_declared(snaps.variables(variable))
    record.add_coord("time", t, "s", "time")
    record.add_labels("axis", ["x", "y", "z"], "axis")
    return record.dataset(status, wall, **record_attrs(g, snaps))


def balance_series(t, rows: dict, g: dict) -> dict:
    """With an orifice, against time t (s): the mass that has left the cup (kg, centres below
    the bottom), the extrudate's volume flow ṁ/ρ₀ (m³/s: the slope of that mass over the
    samples within ±5 % of the compression time, ρ₀ the material's density at rest), the
    piston's swept rate A_p × its downward speed (m³/s), the barrel's bulk density (the mass
    inside over A_p × (plate height − bottom), kg/m³) over its start value, the piston
    pressure F/A_p (Pa)."""
    area, rho0 = g["area"], g["density"]
    out_mass = np.asarray(rows["extruded_mass"], float)
    phase = np.asarray(rows["phase"], int)
    speed = np.where(phase == 0, g["v"], -g["v_up"] if g["t_h"] > 0 else 0.0)
    height = g["hi_z"] + np.asarray(rows["plate_z"], float) - g["lo_z"]
    density = np.asarray(rows["barrel_mass"], float) / (area * height)
    return {"extruded_mass": out_mass,
            "volume_flow": running_slope(t, out_mass, 0.05 * g["t_c"]) / rho0,
            "swept_rate": area * speed,
            "barrel_density_ratio": density / density[0] if len(density) else density,
            "piston_pressure": np.asarray(rows["plate_force"], float) / area}


def running_slope(t, y, half: float):
    """dy/dt (per s) at each t: the least-squares slope of y over the samples within ±half
    (s) of it (nan where fewer than two)."""
    t, y = np.asarray(t, float), np.asarray(y, float)
    out = np.full(len(t), np.nan)
    for k, tk in enumerate(t):
        near = np.abs(t - tk) <= half
        if near.sum() >= 2 and np.ptp(t[near]) > 0:
            out[k] = np.polyfit(t[near], y[near], 1)[0]
    return out


def add_mass_balance(record, law, t, rows: dict, g: dict):
    """The mass balance's series (:func:`balance_series`) and summary
    (:func:`balance_summary`) on ``record``."""
    series = balance_series(t, rows, g)
    for name, units, words in (
            ("extruded_mass", "kg", "mass of the particles whose centre is below the bottom"),
            ("volume_flow", "m3/s", "the extrudate's volume flow ṁ/ρ₀ (ṁ the slope of "
                                    "extruded_mass over ±5 % of the compression time)"),
            ("swept_rate", "m3/s", "the piston's swept rate A_p v_p (A_p the cup's "
                                   "cross-section, v_p its downward speed)"),
            ("barrel_density_ratio", "1", "the barrel's bulk density, the mass inside over "
                                          "A_p × (plate height − bottom), over its start value"),
            ("piston_pressure", "Pa", "plate force over A_p")):
        record.add(name, "time", series[name], units, words)
    record.add_scalars(balance_summary(law, t, series, g))


def balance_summary(law, t, series: dict, g: dict) -> dict:
    """Over the steady window run.balance_window (fractions of the compression time): the
    extrudate's volume flow (the least-squares slope of the mass out over ρ₀) over the swept
    rate A_p v_p, the barrel's density ratio at the window's end and mean, the mean piston
    pressure; the slot's Reynolds-like number ρ₀ S u w/η₀ and Weissenberg number λ_max u/w
    (u = A_p v_p/(w D) the mean speed in the slot of width w, depth D; S the compression's
    mass scaling; η₀ = Σμ, λ_max of the record's law)."""
    from tibpm.mechanics import linear_prediction as pp

    w0, w1 = g["window"][0] * g["t_c"], g["window"][1] * g["t_c"]
    tol = 0.5 * g["dt"][0]
    inside = (t >= w0 - tol) & (t <= w1 + tol)
    nan = float("nan")
    swept = g["area"] * g["v"]
    reached = inside.sum() >= 3 and t[-1] >= w1 - tol
    flow = (float(np.polyfit(t[inside], series["extruded_mass"][inside], 1)[0]) / g["density"]
            if reached else nan)
    end = int(np.flatnonzero(inside)[-1]) if reached else None
    u = swept / (g["orifice"] * g["depth"])
    arms = law.as_maxwell_arms() or {}
    eta0 = pp.zero_shear_viscosity(law)
    lam = float(np.max(np.asarray(arms["mu"]) / np.asarray(arms["k"]))) if arms else nan
    what = f"over t = {w0:.4g} to {w1:.4g} s (run.balance_window {list(g['window'])})"
    return {"balance_window_start": (w0, "s", "start of the mass balance's steady window"),
            "balance_window_end": (w1, "s", "end of the mass balance's steady window"),
            "swept_rate_steady": (swept, "m3/s", "A_p v_p"),
            "volume_flow_steady": (flow, "m3/s", "slope of extruded_mass over ρ₀ " + what),
            "mass_balance_ratio": (flow / swept, "1", "volume flow over A_p v_p " + what),
            "barrel_density_ratio_end": (float(series["barrel_density_ratio"][end])
                                         if reached else nan, "1",
                                         "barrel density over its start at the window's end"),
            "barrel_density_ratio_mean": (float(np.mean(series["barrel_density_ratio"][inside]))
                                          if reached else nan, "1", "its mean " + what),
            "piston_pressure_mean": (float(np.mean(series["piston_pressure"][inside]))
                                     if reached else nan, "Pa", "mean F/A_p " + what),
            "slot_reynolds_number": (g["density"] * g["scaling"][0] * u * g["orifice"] / eta0,
                                     "1", "ρ₀ S u w/η₀, u = A_p v_p/(w D) in the slot"),
            "slot_weissenberg_number": (lam * u / g["orifice"], "1", "λ_max u/w")}


def record_attrs(g: dict, snaps) -> dict:
    """The record's attributes of the figures ``g`` of :func:`build_press` and the VTK files."""
    return dict(particles=g["n"], bonds=g["nb"], material_height_m=g["h_mat"],
                bonded_height_m=g["h_bond"], cup_area_m2=g["area"],
                uniaxial_strain_factor=g["factor"], bulk_density_kg_m3=g["density"],
                time_step_s=list(g["dt"]), critical_time_step_s=list(g["crit"]),
                steps=list(g["steps"]), mass_scaling=list(g["scaling"]),
                mass_scaling_note="compression at the real density; hold masses × "
                                  f"{g['scaling'][1]:g}, velocities zeroed when the plate "
                                  "stops",
                lowest_eigenfrequency_rad_s=list(g["omega1"]),
                outlet=(f"slot of {g['orifice']:g} m along y in the bottom: the uniaxial-strain "
                        "prediction does not apply" if g["orifice"] else "closed cup"),
                vtk_files=process.json_list(snaps.files), **g["walls"],
                **process.volumetric_attrs(g["bulk"], g["volumetric"]), **kernel_attrs(g))


def kernel_attrs(g: dict) -> dict:
    """The record's attributes of the kernel material (none for the bonded network: its
    records stay as they were)."""
    if "kernel" not in g:
        return {}
    return {"material": "kernel_stress", **g["kernel"],
            "prediction_note": "the closed cup's uniaxial strain of the kernel material: "
                               "4/3 × Boltzmann(G of the material law) + K ε (small strain)"}


def phase_summary(law, t, stress, predicted, g, pp) -> dict:
    """Compression-phase viscosity σ(t_c)/(ε̇ M) and relaxation-phase viscosity (the relaxed
    stress integral over ε(t_c) M), measured and exact, beside the source's μ′(2π v/h_mat)
    and η₀ = Σμ (Pa·s, per unit factor M so they compare with the law's shear numbers)."""
    rate = g["v"] / g["h_bond"]
    nan = float("nan")
    out = {"source_rate": (g["v"] / g["h_mat"], "1/s", "the source's ε̇ = v_plate/h_mat"),
           "heuristic_compression_viscosity": (
               float(pp.dynamic_viscosity(law, 2 * math.pi * g["v"] / g["h_mat"])), "Pa s",
               "the source's estimate μ′(ω = 2π v_plate/h_mat)"),
           "heuristic_relaxation_viscosity": (pp.zero_shear_viscosity(law), "Pa s",
                                              "the source's estimate η₀ = Σ μ_i")}
    at_c = np.flatnonzero(np.isclose(t, g["t_c"], rtol=0, atol=0.5 * g["dt"][0]))
    m = g["factor"]
    if len(at_c):
        i = at_c[0]
        out["compression_viscosity"] = (stress[i] / (rate * m), "Pa s",
                                        "measured σ(t_c)/(ε̇ M), ε̇ = v/H")
        out["compression_viscosity_exact"] = (predicted[i] / (rate * m), "Pa s",
                                              "exact ∫_0^t_c G_law = σ_pred(t_c)/(ε̇ M)")
    hold = t >= g["t_c"] - 0.5 * g["dt"][0]
    if hold.sum() >= 3 and t[-1] > g["t_c"]:
        eps = rate * g["t_c"]
        out["relaxation_viscosity"] = (
            pp.relaxation_viscosity(t[hold], stress[hold], g["t_c"] - g["dt"][0], eps) / m,
            "Pa s", "measured ∫_hold (σ − σ_end) dt/(ε(t_c) M)")
        out["relaxation_viscosity_exact"] = (
            pp.relaxation_viscosity(t[hold], predicted[hold], g["t_c"] - g["dt"][0], eps) / m,
            "Pa s", "the same integral of the exact prediction")
    out["relaxation_viscosity_limit"] = (pp.ramp_relaxation_limit(law, g["t_c"]), "Pa s",
                                         "exact value for an endless hold: Σ μ_i τ_i "
                                         "(1 − e^{−t_c/τ_i})/t_c (η₀ only for t_c ≪ τ_i)")
    for key in ("compression_viscosity", "compression_viscosity_exact", "relaxation_viscosity",
                "relaxation_viscosity_exact"):
        out.setdefault(key, (nan, "Pa s", "not reached"))
    return out


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"checkpoints"})
