"""Scene ``gravity_flow``: a column of bonded material of height H₀ (m) in a closed cup, under
gravity switched on at t = 0, settling (a solid) or flowing (a fluid: no equilibrium spring).

Recorded against time (s): the height H(t) (m, bottom wall to the top of the top layer), the
settlement u_top(t) = H₀ − H(t) (m), the bottom wall's force (N) and the wall shear stress
τ_walls(t) = Σ|F_z| on the four side walls / (perimeter × H(t)) (Pa); over ``run.window``
(fractions of the duration) the flow rate ε̇ (1/s) and the viscosities (Pa·s) of
:func:`flow_summary`.

Prediction, for frictionless walls (uniaxial strain) at small strain: u_top(t) = ρ g H₀²/2 ×
J(t), J the creep compliance of M G_law(t) + K_c (:mod:`tibpm.mechanics.linear_prediction`), ρ
the bulk density (kg/m³, particle mass over the cup's volume), M the network's uniaxial-strain
factor, K_c a [volumetric] term's confined share (Pa; 0 without one). A cubic column of N
layers carries the layers above each bond: (N − 1)/N of it (``settlement_predicted_layers``).

``run.orifice`` > 0 (m) opens the extrusion scene's slot in the bottom over a catch floor
``run.catch_depth`` (m) below it; the record adds the outflow (:func:`outflow_variables`) and
the prediction is only the closed cup's reference. ``run.mass_scaling`` scales inertia only
(the weight stays real). Keys and record variables: docs/process_scenes.md; measured
deviations and the source's estimates: results/process.md.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np

from tibpm.scenes.schema import Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes import cup as process
from tibpm.scenes import kernel_material
from tibpm.laws.params import plain
from tibpm.scenes.runner import SceneRunner

NAME = "gravity_flow"
RUN_SCHEMA = {
    "material": Spec("str", "what carries the material: 'bonds' (the bonded network, with "
                            "[volumetric], breakage and particle contacts) or 'kernel_stress' "
                            "(the particles' own stress on their present neighbours, "
                            "[kernel_stress]; no bonds)", choices=("kernel_stress", "bonds")),
    "duration": Spec("float", "simulated time", "s", gt=0),
    "mass_scaling": Spec("float", "mass scaling S (the weight stays real)", ge=1),
    "local_damping": Spec("float", "local damping α (0: off; settles an elastic column)",
                          ge=0, lt=1),
    "window": Spec("floats", "window [t₀, t₁] of the flow rate, fractions of the duration",
                   ge=0, le=1, length=2),
    "break_strain": Spec("float", "bond breakage at this normal strain (0: unbreakable)",
                         ge=0),
    "orifice": Spec("float", "width of the outlet, a slot along y through the middle of the "
                             "bottom (0: the closed cup; > 0: the material flows out, the "
                             "prediction columns do not apply)", "m", ge=0),
    "particle_contacts": Spec("bool", "Hertz normal contacts between unbonded particles "
                                      "(the walls' E; off: particles pass through each other)"),
    "catch_depth": Spec("float", "with an outlet: depth below the bottom of the catch floor "
                                 "that stops what flowed out", "m", gt=0),
    **process.CUP_SCHEMA,
}
DEFAULTS = common.packaged_defaults(NAME)


def check(scene: Scene):
    process.check_cup(scene)
    g = scene.sections.get("gravity", {}).get("g")
    if g is None or not g[2] < 0:
        raise SceneError(f"[gravity] g = {g}: the column needs gravity along −z")
    w = scene["run"]["window"]
    if not w[0] < w[1]:
        raise SceneError(f"run.window = {w}: expected t₀ < t₁")
    if scene["run"]["orifice"] > 0:
        x, r, _ = common.make_packing(scene)
        width = float((x[:, 0] + r).max() - (x[:, 0] - r).min())
        if not scene["run"]["orifice"] < width:
            raise SceneError(f"run.orifice = {scene['run']['orifice']:g} m: must be narrower "
                             f"than the cup ({width:g} m along x)")
    if kernel_material.given(scene):
        check_kernel(scene)
        process.note_wall_modulus(scene, material_law(scene))
        return
    common.check_scene_networks(scene)
    process.check_walls(scene, lambda system, modulus: weight_stress(scene, system), end_walls=1,
                       reference_modulus=lambda law: reference_modulus(scene, law))


def check_kernel(scene: Scene):
    """run.material = 'kernel_stress': none of the bonded network's settings ([volumetric],
    bond breakage, particle contacts between unbonded particles), naming the key; the
    kernel's own section is checked by :func:`tibpm.scenes.kernel_material.check`."""
    run_cfg = scene["run"]
    for key, value in (scene.sections.get("volumetric") or {}).items():
        raise SceneError(f"volumetric.{key} = {plain(value)!r} with run.material = "
                         "'kernel_stress': the kernel stress holds the volume itself (its K "
                         "from [kernel_stress]); leave [volumetric] out (or run.material = "
                         "'bonds')")
    for key, off in (("break_strain", 0.0), ("particle_contacts", False)):
        if run_cfg[key] != off:
            raise SceneError(f"run.{key} = {plain(run_cfg[key])!r} with run.material = "
                             "'kernel_stress': a setting of the bonded network (there are no "
                             f"bonds; the kernel stress acts between neighbours); set "
                             f"{plain(off)!r} (or run.material = 'bonds')")


def material_law(scene: Scene):
    """The scene's law as given (with run.material = 'kernel_stress' the material's own:
    law.moduli = 'material', not divided by a bulk factor)."""
    from tibpm.laws import make_law

    return make_law(scene.law_name, scene.law_params, scene["law"].get("integrator", "auto"))


def weight_stress(scene: Scene, system) -> float:
    """ρ_eff |g_z| H (Pa): the column's weight over its cross-section, at its base."""
    x, r = system.position, system.radius
    lo, hi = (x - r[:, None]).min(axis=0), (x + r[:, None]).max(axis=0)
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    return float(system.mass.sum() * abs(scene["gravity"]["g"][2]) / area)


def outlet(run_cfg) -> tuple[float, float]:
    """(orifice, catch depth) m of the walls: (0, 0) for the closed cup."""
    w = run_cfg["orifice"]
    return (w, run_cfg["catch_depth"]) if w > 0 else (0.0, 0.0)


def extra_terms(run_cfg) -> list:
    """Breakage, local damping and particle contacts when [run] asks for them (``run_cfg``
    resolved, :func:`tibpm.scenes.cup.resolved_run`: the contacts take the walls' E)."""
    from tibpm.engine import BondBreakage, Contacts, LocalDamping

    return ([BondBreakage(strain=run_cfg["break_strain"])] if run_cfg["break_strain"] else []) + (
        [LocalDamping(run_cfg["local_damping"])] if run_cfg["local_damping"] > 0 else []) + (
        [Contacts(process.wall_material(run_cfg), "hertz", tangential=False,
                  exclude_bonded=True)] if run_cfg["particle_contacts"] else [])


def contact_time_step(terms, system, mass_scale: float) -> float:
    """2/ω (s) of the particle contacts among ``terms`` at their largest overlap (inf
    without them), for masses × ``mass_scale``."""
    from types import SimpleNamespace

    shim = SimpleNamespace(system=system, mass=system.mass * mass_scale)
    return min((t.stable_dt(shim) for t in terms if t.name == "contacts"),
               default=float("inf"))


def describe_terms(scene: Scene) -> list[str]:
    if kernel_material.given(scene):
        from tibpm.engine.catalog import compiled_terms

        p = plan_kernel_column(scene)
        f = common.bond_flags(scene)
        return compiled_terms(p.law, f["alpha"], f["tangential"], f["moments"], (), p.terms,
                              bonds=False)
    law = common.scene_bond_law(scene)
    term, _ = process.cup_volumetric(scene, reference_modulus(scene, law))
    run = process.resolved_run(scene["run"], law)
    return process.cup_describe_terms(scene, False, extra_terms(run) + [term],
                                   scene["run"]["mass_scaling"], *outlet(scene["run"]))


def reference_modulus(scene: Scene, law) -> float:
    """|G*_law(2π/duration)| (Pa): the law's modulus at the run's slowest time scale, the one a
    [volumetric] poisson_ratio target is taken against (K = r × this)."""
    return float(abs(complex(law.complex_modulus(2 * math.pi / scene["run"]["duration"]))))


def outlet_cup(run_cfg: dict, law, lo, hi):
    """(orifice m, catch depth m, the walls' resolved run section, their index,
    the walls' term): the cup around the box lo–hi (m) with the run's outlet and catch floor,
    the walls' contact model and friction from the run section and the law."""
    orifice, catch = outlet(run_cfg)
    wall_run = process.resolved_run(run_cfg, law)
    walls, index = process.cup_walls(lo, hi, process.wall_material(wall_run), None, orifice,
                                     catch)
    return orifice, catch, wall_run, index, process.walls_term(walls, wall_run)


def plan_bonded_column(scene: Scene) -> SimpleNamespace:
    """The bonded network's column, everything but the simulation: the sample and its bond
    law, the cup's walls (with the outlet) and the other terms (breakage, [volumetric]),
    (Δt, Δt_crit) (s) at the scene's mass scaling, and the closed cup's reference: the
    uniaxial-strain factor M and the volumetric term's confined modulus K_c (Pa)."""
    run_cfg = scene["run"]
    system, law, lo, hi = process.build_sample(scene)
    orifice, catch, wall_run, index, wall_term = outlet_cup(run_cfg, law, lo, hi)
    s = run_cfg["mass_scaling"]
    extra = extra_terms(wall_run)
    volumetric, vol_info = process.cup_volumetric(scene, reference_modulus(scene, law))
    terms = (common.scene_terms(scene, s) + [wall_term] + extra
             + ([volumetric] if volumetric else []))
    factor, _ = process.uniaxial_strain_factor(scene)
    restoring = volumetric.linear_restoring(system) if volumetric else None
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    bulk = process.confined_term_modulus(system, restoring, area) if volumetric else 0.0
    dt, crit = process.time_step(scene, system, law, wall_term, s, restoring)
    crit = min(crit, contact_time_step(extra, system, s))
    return SimpleNamespace(system=system, law=law, lo=lo, hi=hi, index=index,
                           wall_term=wall_term, terms=terms, kernel=None,
                           breakage=next((t for t in extra if t.name == "bond breakage"), None),
                           dt=min(dt, scene["time"]["safety_factor"] * crit), crit=crit,
                           orifice=orifice, catch=catch, factor=factor, bulk=bulk,
                           info=vol_info)


def plan_kernel_column(scene: Scene) -> SimpleNamespace:
    """:func:`plan_bonded_column` of a material carried by the kernel stress
    (run.material = 'kernel_stress'): the packing's system without bonds, the material law,
    the cup's walls (Hertz/Coulomb, touching the particles at their radius) and gravity, the
    kernel term (no mirrors: the walls hold the material), Δt = safety × Δt_crit, Δt_crit =
    min(the walls' limit, the term's stable Δt) at the scene's mass scaling (s); the closed
    cup's reference the material's uniaxial-strain modulus K + 4/3 G(t) (M = 4/3, K_c = K)."""
    run_cfg = scene["run"]
    x, r, box = common.make_packing(scene)
    system = kernel_material.unbonded(common.make_system(scene, x, r, box))
    lo = (system.position - system.radius[:, None]).min(axis=0)
    hi = (system.position + system.radius[:, None]).max(axis=0)
    law = material_law(scene)
    orifice, catch, wall_run, index, wall_term = outlet_cup(run_cfg, law, lo, hi)
    s = run_cfg["mass_scaling"]
    kernel, info = kernel_material.term(scene, system, box, 2 * math.pi / run_cfg["duration"])
    dt_walls = process.walls_time_step(system, wall_term, s)
    dt_kernel = kernel_material.stable_dt(kernel, system, s)
    info.update(kernel_stable_time_step_s=dt_kernel, walls_time_step_s=dt_walls)
    terms = common.scene_terms(scene, s) + [wall_term, kernel] + extra_terms(wall_run)
    crit = min(dt_walls, dt_kernel)
    return SimpleNamespace(system=system, law=law, lo=lo, hi=hi, index=index,
                           wall_term=wall_term, terms=terms, kernel=kernel, breakage=None,
                           dt=scene["time"]["safety_factor"] * crit, crit=crit,
                           orifice=orifice, catch=catch, factor=4.0 / 3.0,
                           bulk=kernel.bulk_modulus, info=info)


def build_column(scene: Scene, out_dir) -> SimpleNamespace:
    """The column's parts (:func:`plan_bonded_column` or, run.material = 'kernel_stress',
    :func:`plan_kernel_column`): the sample and its law, the cup's walls (with the outlet) and
    the other terms, the top layer, the time step (s) and step count, the simulation, the
    snapshots and the figures the record states (m, m², kg/m³, m/s², Pa)."""
    from pathlib import Path

    from tibpm.engine import Simulation

    run_cfg = scene["run"]
    p = plan_kernel_column(scene) if kernel_material.given(scene) else plan_bonded_column(scene)
    system, lo, hi, s = p.system, p.lo, p.hi, run_cfg["mass_scaling"]
    z = system.position[:, 2]
    # the top layer: the highest centres (with an outlet: those within a mean diameter of the
    # highest, so the surface of a random packing is a layer, not one particle)
    top = ((z >= z.max() - 2 * float(system.radius.mean())) if p.orifice
           else np.isclose(z, z.max()))
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    perimeter = float(2 * ((hi[0] - lo[0]) + (hi[1] - lo[1])))
    h0 = float(hi[2] - lo[2])
    n_steps = max(1, int(round(run_cfg["duration"] / p.dt)))
    sim = Simulation(system, p.law, p.dt, terms=p.terms, **common.bond_flags(scene))
    if s != 1.0:
        sim.set_masses(system.mass * s, system.inertia * s)
    snaps = process.Snapshots(process.snapshot_times(n_steps * p.dt, run_cfg["snapshots"]),
                              system.position, system.radius, system.bond_i, system.bond_j,
                              (Path(out_dir) / f"{scene.name}_vtk") if run_cfg["vtk"] else None,
                              scene.name)
    return SimpleNamespace(
        system=system, law=p.law, lo=lo, index=p.index, wall_term=p.wall_term,
        breakage=p.breakage, kernel=p.kernel, top=top, top_r=float(system.radius[top].mean()),
        sim=sim, snaps=snaps, dt=p.dt, crit=p.crit, n_steps=n_steps, orifice=p.orifice,
        catch=p.catch, area=area, perimeter=perimeter, h0=h0, h_bond=float(z.max() - z.min()),
        density=float(system.mass.sum() / (area * h0)), g=-float(scene["gravity"]["g"][2]),
        factor=p.factor, bulk=p.bulk, vol_info=p.info, mass_scaling=s,
        walls=process.wall_attrs(run_cfg, p.law))


def kernel_row(rows: dict, col: SimpleNamespace, x):
    """Append the kernel material's state of the particles inside the cup (centres x (N, 3)
    m): Σ V0_i J_i (m³) and the smallest, mean and largest J_i."""
    j = col.kernel.volume_ratio()
    inside = x[:, 2] > col.lo[2]
    ji = j[inside] if inside.any() else np.full(1, np.nan)
    rows["kernel_volume"].append(float(np.sum(col.kernel.v0_host[inside] * j[inside])))
    rows["volume_ratio_min"].append(float(ji.min()))
    rows["volume_ratio_mean"].append(float(ji.mean()))
    rows["volume_ratio_max"].append(float(ji.max()))


KERNEL_ROWS = (("kernel_volume", "m3", "the kernel material's volume inside the cup, Σ V0_i J_i "
                                       "over the particles above the bottom"),
               ("volume_ratio_min", "1", "smallest J_i of the particles inside"),
               ("volume_ratio_mean", "1", "mean J_i of the particles inside"),
               ("volume_ratio_max", "1", "largest J_i of the particles inside"))


def run(scene: Scene, out_dir, progress: bool = True, checkpoints=None):
    """Run the column; write ``OUT/NAME.nc`` (and VTK files under ``OUT/NAME_vtk/``); return
    its path. A run stopped early keeps its record, marked partial. checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (checkpoints in the run, with the rows
    and snapshots so far; its ``resumed`` state is where the run goes on from)."""
    from tibpm.io.record import KeptRecord, record_path
    from tibpm.scenes.checkpoints import phase_runner

    t_start = time.perf_counter()
    col = build_column(scene, out_dir)
    system, sim, breakage = col.system, col.sim, col.breakage
    kernel = col.kernel
    rows = {k: [] for k in ("time", "height", "bottom_force", "wall_shear", "broken",
                            "outflow", "outflow_mass", "side_force", "floor_force")
            + (tuple(name for name, _, _ in KERNEL_ROWS) if kernel is not None else ())}
    reporter = common.Progress(col.n_steps, progress)

    def sample(sm):
        sample_row(rows, sm.time, sm.x.to_numpy(), col.wall_term.record(sm)["wall_force"][0],
                   col.index, col.lo[2], col.top, col.top_r, system.mass, col.perimeter)
        rows["broken"].append(int(breakage.count[None]) if breakage else 0)
        if kernel is not None:
            kernel_row(rows, col, sm.x.to_numpy())
        col.snaps.offer(sm, process.broken_mask(breakage, system.n_bonds))
        reporter.reach(sm.step_count, f"step {sm.step_count} of {col.n_steps}", every=0.1)

    def dataset(status):
        reporter.reach(sim.step_count, f"{sim.step_count} of {col.n_steps} steps")
        return make_record(scene, col, rows, status, time.perf_counter() - t_start)

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        sample(sim)
        phase_runner(checkpoints, rows, col.snaps)(
            "flow", sim, col.n_steps, max(1, col.n_steps // scene["run"]["samples"]), sample,
            col.crit)
        reporter.reach(col.n_steps, f"{system.n_particles} particles, {system.n_bonds} "
                                      f"bonds, {col.n_steps} steps of {col.dt:.3g} s")
    if checkpoints is not None:
        checkpoints.finished()
    return kept.path


def make_record(scene, col: SimpleNamespace, rows: dict, status: str, wall: float):
    """The record of the column ``col`` (:func:`build_column`) sampled in ``rows`` (dim time):
    height and settlement (m) beside their predictions, wall forces and outflow, the window's
    flow rates and viscosities, the snapshots."""
    from tibpm.io.record import RecordBuilder, variable
    from tibpm.mechanics import linear_prediction as pp

    law, h0, window = col.law, col.h0, scene["run"]["window"]
    t = np.asarray(rows["time"], float)
    height = np.asarray(rows["height"], float)
    settle_pred = pp.column_settlement(law, col.density, col.g, h0, t, col.factor, col.bulk)
    summary = flow_summary(law, t, height, h0 - settle_pred, np.asarray(rows["wall_shear"]),
                           window, h0, col.density, col.g, col.factor, pp)
    outflow_mass = np.asarray(rows["outflow_mass"], float)
    height_volume = h0 * (1.0 - outflow_mass / float(col.system.mass.sum()))
    summary.update(outflow_summary(t, height_volume, outflow_mass, window, h0, summary))
    record = RecordBuilder(scene, law)
    record.add("height", "time", height, "m", "column height H(t)")
    record.add("settlement", "time", h0 - height, "m", "settlement H₀ − H(t)")
    record.add("settlement_predicted", "time", settle_pred, "m",
               "exact ρ g H₀²/2 × J_M(t), J_M the creep compliance of M G_law(t) + K_c "
               "(frictionless walls, small strain)")
    record.add("settlement_predicted_layers", "time", settle_pred * col.h_bond / h0, "m",
               "the prediction for a layered column (cubic): × H_bond/H₀ = (N − 1)/N, each "
               "bond layer carrying the layers above it")
    band = process.prediction_band(scene, lambda lw: pp.column_settlement(
        lw, col.density, col.g, h0, t, col.factor, col.bulk))
    if band is not None:
        record.add("settlement_predicted_low", "time", band[0], "m",
                   "low edge of settlement_predicted's " + band[2])
        record.add("settlement_predicted_high", "time", band[1], "m",
                   "high edge of settlement_predicted's " + band[2])
    record.add("bottom_force", "time", rows["bottom_force"], "N",
               "force of the column on the bottom wall, down positive")
    record.add("wall_shear_stress", "time", rows["wall_shear"], "Pa",
               "τ_walls = Σ|F_z| on the side walls / (perimeter H)")
    record.add("broken_bonds", "time", np.asarray(rows["broken"], np.int32), "1",
               "bonds broken so far")
    record.add_declared(outflow_variables(rows, height, height_volume, h0, variable))
    if col.kernel is not None:
        for name, units, words in KERNEL_ROWS:
            record.add(name, "time", np.asarray(rows[name], float)[:len(t)], units, words)
    record.add_scalars(summary)
    record.add_declared(col.snaps.variables(variable))
    record.add_coord("time", t, "s", "time")
    record.add_labels("axis", ["x", "y", "z"], "axis")
    return record.dataset(status, wall, **record_attrs(col, pp))


def record_attrs(col: SimpleNamespace, pp) -> dict:
    """The record's attributes of the column ``col`` (:func:`build_column`): its geometry,
    the run's time step and mass scaling, the elastic settlement (m), outlet and volumetric
    term."""
    # the equilibrium confined modulus (Pa): the law's spring × M (an elastic law: its k) + K_c
    arms = col.law.as_maxwell_arms()
    equilibrium = col.factor * (float(arms["k_e"]) if arms is not None else 0.0) + col.bulk
    return dict(particles=col.system.n_particles, bonds=col.system.n_bonds,
                initial_height_m=col.h0, cup_area_m2=col.area, cup_perimeter_m=col.perimeter,
                bulk_density_kg_m3=col.density, uniaxial_strain_factor=col.factor,
                time_step_s=col.dt, critical_time_step_s=col.crit, steps=col.sim.step_count,
                mass_scaling=col.mass_scaling, elastic_settlement_m=(
                    pp.elastic_column_settlement(col.density, col.g, col.h0, equilibrium)
                    if equilibrium > 0 else float("nan")),
                vtk_files=process.json_list(col.snaps.files), **col.walls,
                **outlet_attrs(col.orifice, col.catch),
                **(dict(material="kernel_stress", **col.vol_info)
                   if col.kernel is not None
                   else process.volumetric_attrs(col.bulk, col.vol_info)))


def flow_summary(law, t, height, height_pred, wall_shear, window, h0, density, g, factor, pp):
    """The window's flow rate and viscosities: ε̇ = |H(t₀) − H(t₁)|/(H₀(t₁ − t₀)) (1/s, measured
    and of the exact prediction; H₀ the initial height: the bonds' strains are engineering
    strains and each bond layer carries the same weight however far the column has compacted,
    so in steady creep this ε̇ is constant), and in Pa·s:

    - ``viscosity_walls`` = τ̄_walls/ε̇, the source's μ′_sim; it needs wall friction and a
      lateral pressure (0 on a cubic lattice, whose Poisson ratio 0 presses nothing on the
      side walls);
    - ``viscosity_axial`` = ρ g H₀/(2 ε̇ M), the mean axial stress over the mean strain rate per
      unit factor: the law's η₀ in steady creep of a Maxwell fluid with frictionless walls
      (× N/(N − 1) on a layered lattice); ``viscosity_axial_exact`` the same of the prediction;
    - ``heuristic_viscosity`` = μ′(ω = 2π ε̇) of the law, the source's estimate."""
    nan = float("nan")
    out = {}
    if len(t) >= 3:
        t0, t1 = window[0] * t[-1], window[1] * t[-1]
        i0, i1 = int(np.argmin(abs(t - t0))), int(np.argmin(abs(t - t1)))
    if len(t) < 3 or i1 <= i0:
        return {k: (nan, "1", "not reached") for k in
                ("flow_rate", "flow_rate_exact", "viscosity_walls", "viscosity_axial",
                 "viscosity_axial_exact", "heuristic_viscosity")}
    span = t[i1] - t[i0]
    rate = abs(height[i0] - height[i1]) / (h0 * span)
    rate_exact = abs(height_pred[i0] - height_pred[i1]) / (h0 * span)
    tau = float(np.mean(wall_shear[i0:i1 + 1]))
    out["flow_rate"] = (rate, "1/s", "ε̇ = |H(t₀) − H(t₁)|/(H₀(t₁ − t₀))")
    out["flow_rate_exact"] = (rate_exact, "1/s", "the same of the exact prediction")
    out["wall_shear_stress_mean"] = (tau, "Pa", "mean τ_walls over the window")
    out["viscosity_walls"] = (tau / rate if rate > 0 else nan, "Pa s",
                              "the source's μ′_sim = τ_walls/ε̇")
    out["viscosity_axial"] = (density * g * h0 / (2 * rate * factor) if rate > 0 else nan,
                              "Pa s", "ρ g H₀/(2 ε̇ M): mean axial stress over ε̇, per factor")
    out["viscosity_axial_exact"] = (density * g * h0 / (2 * rate_exact * factor)
                                    if rate_exact > 0 else nan, "Pa s",
                                    "the same from the exact prediction")
    out["heuristic_viscosity"] = (float(pp.dynamic_viscosity(law, 2 * math.pi * rate))
                                  if rate > 0 else nan, "Pa s",
                                  "the source's estimate μ′(ω = 2π ε̇) of the law")
    out["zero_shear_viscosity"] = (pp.zero_shear_viscosity(law), "Pa s", "η₀ = Σ μ_i")
    return out


def sample_row(rows, t, x, forces, index, z_bottom, top, top_r, mass, perimeter):
    """Append one sample to ``rows``: time t (s); from the centres x (N, 3) m and the walls'
    forces (W, 3) N: H (the top layer's mean height inside, m; ``top`` (N,) bool, its radius
    ``top_r`` m), the outflow below ``z_bottom`` (m; ``mass`` (N,) kg), the bottom's, side
    walls' and floor's vertical forces (N, down positive) and τ_walls (Pa)."""
    inside = x[:, 2] > z_bottom
    surface = top & inside
    height = float(x[surface, 2].mean() + top_r - z_bottom) if surface.any() else 0.0
    rows["time"].append(t)
    rows["height"].append(height)
    rows["outflow"].append(int(np.sum(~inside)))
    rows["outflow_mass"].append(float(mass[~inside].sum()))
    rows["bottom_force"].append(-float(forces[index["bottom"], 2].sum()))
    rows["side_force"].append(-float(forces[index["sides"], 2].sum()))
    rows["floor_force"].append(-float(forces[index["floor"], 2]) if "floor" in index else 0.0)
    rows["wall_shear"].append(float(np.abs(forces[index["sides"], 2]).sum())
                              / (perimeter * height) if height > 0 else 0.0)


def outflow_variables(rows, height, height_volume, h0: float, variable) -> dict:
    """The record's wall-force and outflow variables (dims time) of the sample ``rows``."""
    outflow_mass = np.asarray(rows["outflow_mass"], float)
    return {
        "side_force_z": variable("time", rows["side_force"], "N",
                                 "force of the column on the side walls along z, down "
                                 "positive (signed: the walls' share of the weight)"),
        "floor_force": variable("time", rows["floor_force"], "N",
                                "force on the catch floor, down positive (0 without an "
                                "outlet)"),
        "outflow_particles": variable("time", np.asarray(rows["outflow"], np.int32), "1",
                                      "particles whose centre is below the bottom "
                                      "(through the outlet)"),
        "outflow_mass": variable("time", outflow_mass, "kg",
                                 "mass of the particles below the bottom"),
        "density_ratio": variable("time", density_ratio(height, height_volume, h0), "1",
                                  "bulk density inside over the initial one: "
                                  "(height_volume/H)/(H₀/H(0)) (a level surface; 1: no "
                                  "compaction)"),
        "height_volume": variable("time", height_volume, "m",
                                  "H₀ × the mass fraction still inside: the height of the "
                                  "material inside at its initial bulk density (the "
                                  "volume inside over A)"),
    }


def density_ratio(height, height_volume, h0: float):
    """(T,) the bulk density inside over the initial one, (height_volume/H)/(H₀/H(0)) (H, m:
    the top layer's height; nan where nothing is inside)."""
    if not len(height):
        return np.zeros(0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(height > 0, height_volume / height, np.nan) * height[0] / h0


def outlet_attrs(orifice: float, catch: float) -> dict:
    """The record's outlet attributes (none for the closed cup: its record stays as it was)."""
    if not orifice:
        return {}
    return {"outlet": f"slot of {orifice:g} m along y in the bottom; side walls end at the "
                      f"bottom; catch floor {catch:g} m below it: the frictionless creep "
                      "prediction does not apply",
            "orifice_m": float(orifice), "catch_depth_m": float(catch)}


def outflow_summary(t, height_volume, outflow_mass, window, h0, summary) -> dict:
    """The window's ε̇ of the volume inside (H = H₀ × mass fraction inside) and μ′_sim with
    it; the mean outflow rate (kg/s)."""
    nan = float("nan")
    if len(t) < 3:
        return {}
    i0 = int(np.argmin(abs(t - window[0] * t[-1])))
    i1 = int(np.argmin(abs(t - window[1] * t[-1])))
    if i1 <= i0:
        return {}
    span = t[i1] - t[i0]
    rate = abs(height_volume[i0] - height_volume[i1]) / (h0 * span)
    tau = summary.get("wall_shear_stress_mean", (nan,))[0]
    return {"flow_rate_volume": (rate, "1/s", "ε̇ of H = H₀ × the mass fraction inside"),
            "viscosity_walls_volume": (tau / rate if rate > 0 else nan, "Pa s",
                                       "τ_walls/ε̇ with that ε̇"),
            "outflow_rate": ((outflow_mass[i1] - outflow_mass[i0]) / span, "kg/s",
                             "mass leaving through the outlet over the window")}


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"checkpoints"})
