"""Scene ``gravity_flow``: a column of bonded material of height H₀ in a closed cup, under
gravity switched on at t = 0, settling (a solid) or flowing (a fluid: no equilibrium spring).

Recorded against time: the height H(t) (bottom wall to the top of the top layer), the
settlement u_top(t) = H₀ − H(t), the bottom wall's force, and the wall shear stress
τ_walls(t) = Σ|F_z| on the four side walls / (perimeter × H(t)).

Exact prediction (physics.md "Process predictions"), for frictionless walls (uniaxial strain)
at small strain: u_top(t) = ρ g H₀²/2 × J_law(t)/M (tibpm.mechanics.linear_prediction), ρ the
bulk density (particle mass over the cup's volume), M the network's uniaxial-strain factor;
ρ g H₀²/(2 M k) at equilibrium for an elastic k. A cubic column of N layers carries the weight
of the layers above each bond, so its exact settlement is m g N(N − 1)/(2y) = the continuum
value × (N − 1)/N (``settlement_predicted_layers``): the first-order lattice error, 1/N.

Viscosities over the window [t₀, t₁] (``run.window``, fractions of the duration), with the
source's ε̇ = |H(t₀) − H(t₁)|/(H₀(t₁ − t₀)), H₀ the initial height (the bonds' strains are
engineering strains of their rest lengths, and each bond layer carries the same weight however
far the column has compacted, so in steady creep this ε̇ is constant):

- ``viscosity_walls`` = τ̄_walls/ε̇: the source's μ′_sim (it saw 142.2 against μ′(2π ε̇) =
  107.9 Pa·s for its material 2). It needs wall friction and a lateral pressure: a cubic
  lattice (Poisson ratio 0) presses nothing on the side walls, so it is 0 there.
- ``viscosity_axial`` = ρ g H₀/(2 ε̇ M): the mean axial stress of the column over its mean
  strain rate, per unit factor — the law's η₀ in steady creep of a Maxwell fluid with
  frictionless walls (× N/(N − 1) on a layered lattice); ``viscosity_axial_exact`` the same
  from the exact prediction.
- ``heuristic_viscosity`` = μ′(ω = 2π ε̇) of the law, the source's estimate.

A volumetric term ([volumetric]; a poisson_ratio target is taken against
|G*_law(2π/duration)|) adds its confined share K_c (Pa,
:func:`tibpm.scenes.cup.confined_term_modulus`) in parallel: the settlement is then
ρ g H₀²/2 × J(t) of M G_law(t) + K_c, bounded by ρ g H₀²/(2 (M k_e + K_c)) even for a fluid
law (k_e = 0): the column no longer flows, it creeps to a rest.

Outlet (``run.orifice`` > 0, m): the bottom gets the extrusion scene's slot of that width
along y through its middle (:func:`tibpm.scenes.cup.cup_walls`), the side walls end at the
bottom (rectangles, so what left touches none of them and τ_walls is the container's), and a
catch floor lies ``run.catch_depth`` below the bottom: what flowed out comes to rest there, so
its speed (and the kinetic energy the stability check watches) stays bounded; its particles
still cost their steps (there is no removal). With an outlet H(t) is the mean top-layer height
over the top layer's particles still inside (centres above the bottom; the top layer: the
centres within a mean diameter of the highest), τ_walls uses it for the wetted area, and the
record adds ``outflow_particles``, ``outflow_mass`` (kg) and ``height_volume`` = H₀ × the mass
fraction inside (the volume inside over the area, at the initial bulk density), whose ε̇ is
``flow_rate_volume``. The creep prediction columns are then only the closed cup's reference.
``run.particle_contacts`` adds Hertz normal contacts between unbonded particles (the walls'
E; off by default: the particles of a bonded network then pass through each other).
The closed cup (orifice 0, the default) records H as before (its top layer: the highest
centres) and nothing leaves.

Mass scaling by ``run.mass_scaling`` keeps the real weight (tibpm.engine.terms.gravity), so a
static load is right; only inertia (the transient after gravity is switched on) is scaled.
``run.local_damping`` (PFC local damping, 0: off) settles an elastic column to rest.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tibpm.scenes.schema import Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes import cup as process

NAME = "gravity_flow"
RUN_SCHEMA = {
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


def outlet(run_cfg) -> tuple[float, float]:
    """(orifice, catch depth) m of the walls: (0, 0) for the closed cup."""
    w = run_cfg["orifice"]
    return (w, run_cfg["catch_depth"]) if w > 0 else (0.0, 0.0)


def extra_terms(run_cfg) -> list:
    """Breakage, local damping and particle contacts when [run] asks for them."""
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


def force_terms(scene: Scene) -> list[str]:
    term, _ = process.cup_volumetric(scene, reference_modulus(scene, common.make_law(scene)))
    return process.cup_force_terms(scene, False, extra_terms(scene["run"]) + [term],
                                   scene["run"]["mass_scaling"], *outlet(scene["run"]))


def reference_modulus(scene: Scene, law) -> float:
    """|G*_law(2π/duration)| (Pa): the law's modulus at the run's slowest time scale, the one a
    [volumetric] poisson_ratio target is taken against (K = r × this)."""
    return float(abs(complex(law.complex_modulus(2 * math.pi / scene["run"]["duration"]))))


def run(scene: Scene, out_dir, progress: bool = True):
    """Run the column; write ``OUT/NAME.nc`` (and VTK files under ``OUT/NAME_vtk/``); return
    its path. A run stopped early keeps its record, marked partial."""
    from pathlib import Path

    import xarray as xr

    from tibpm.mechanics import linear_prediction as pp
    from tibpm.engine import Simulation
    from tibpm.io.record import KeptRecord, provenance, record_path, variable

    t_start = time.perf_counter()
    run_cfg = scene["run"]
    system, law, lo, hi = process.build_sample(scene)
    orifice, catch = outlet(run_cfg)
    walls, index = process.cup_walls(lo, hi, process.wall_material(run_cfg), None, orifice,
                                     catch)
    wall_term = process.walls_term(walls, run_cfg)
    s = run_cfg["mass_scaling"]
    extra = extra_terms(run_cfg)
    volumetric, vol_info = process.cup_volumetric(scene, reference_modulus(scene, law))
    terms = (common.scene_terms(scene, s) + [wall_term] + extra
             + ([volumetric] if volumetric else []))
    breakage = next((t for t in extra if t.name == "bond breakage"), None)
    z = system.position[:, 2]
    # the top layer: the highest centres (with an outlet: those within a mean diameter of the
    # highest, so the surface of a random packing is a layer, not one particle)
    top = (z >= z.max() - 2 * float(system.radius.mean())) if orifice else np.isclose(z, z.max())
    area = float((hi[0] - lo[0]) * (hi[1] - lo[1]))
    perimeter = float(2 * ((hi[0] - lo[0]) + (hi[1] - lo[1])))
    h0 = float(hi[2] - lo[2])
    h_bond = float(z.max() - z.min())
    density = float(system.mass.sum() / (area * h0))
    g = -float(scene["gravity"]["g"][2])
    factor, _ = process.uniaxial_strain_factor(scene)
    restoring = volumetric.linear_restoring(system) if volumetric else None
    bulk = process.confined_term_modulus(system, restoring, area) if volumetric else 0.0
    dt, crit = process.time_step(scene, system, law, wall_term, s, restoring)
    crit = min(crit, contact_time_step(extra, system, s))
    dt = min(dt, scene["time"]["safety_factor"] * crit)
    n_steps = max(1, int(round(run_cfg["duration"] / dt)))
    sim = Simulation(system, law, dt, terms=terms, **common.bond_flags(scene))
    if s != 1.0:
        sim.set_masses(system.mass * s, system.inertia * s)
    snaps = process.Snapshots(process.snapshot_times(n_steps * dt, run_cfg["snapshots"]),
                              system.position, system.radius, system.bond_i, system.bond_j,
                              (Path(out_dir) / f"{scene.name}_vtk") if run_cfg["vtk"] else None,
                              scene.name)
    rows = {k: [] for k in ("time", "height", "bottom_force", "wall_shear", "broken",
                            "outflow", "outflow_mass", "side_force", "floor_force")}
    mass = system.mass
    reporter = common.Progress(n_steps, progress)
    top_r = float(system.radius[top].mean())
    # the equilibrium confined modulus (Pa): the law's spring × M (an elastic law: its k) + K_c
    arms = law.as_maxwell_arms()
    equilibrium = factor * (float(arms["k_e"]) if arms is not None else 0.0) + bulk

    def sample(sm):
        sample_row(rows, sm.time, sm.x.to_numpy(), wall_term.record(sm)["wall_force"][0],
                   index, lo[2], top, top_r, mass, perimeter)
        rows["broken"].append(int(breakage.count[None]) if breakage else 0)
        snaps.offer(sm, process.broken_mask(breakage, system.n_bonds))

    def dataset(status):
        reporter.advance(0, f"{sim.step_count} of {n_steps} steps")
        t = np.asarray(rows["time"], float)
        height = np.asarray(rows["height"], float)
        settle_pred = pp.column_settlement(law, density, g, h0, t, factor, bulk)
        summary = flow_summary(law, t, height, h0 - settle_pred, np.asarray(rows["wall_shear"]),
                               run_cfg["window"], h0, density, g, factor, pp)
        outflow_mass = np.asarray(rows["outflow_mass"], float)
        height_volume = h0 * (1.0 - outflow_mass / float(mass.sum()))
        summary.update(outflow_summary(t, height_volume, outflow_mass, run_cfg["window"], h0,
                                       summary))
        return xr.Dataset(
            {"height": variable("time", height, "m", "column height H(t)"),
             "settlement": variable("time", h0 - height, "m", "settlement H₀ − H(t)"),
             "settlement_predicted": variable("time", settle_pred, "m",
                                              "exact ρ g H₀²/2 × J_M(t), J_M the creep "
                                              "compliance of M G_law(t) + K_c (frictionless "
                                              "walls, small strain)"),
             "settlement_predicted_layers": variable(
                 "time", settle_pred * h_bond / h0, "m",
                 "the prediction for a layered column (cubic): × H_bond/H₀ = (N − 1)/N, each "
                 "bond layer carrying the layers above it"),
             "bottom_force": variable("time", rows["bottom_force"], "N",
                                      "force of the column on the bottom wall, down positive"),
             "wall_shear_stress": variable("time", rows["wall_shear"], "Pa",
                                           "τ_walls = Σ|F_z| on the side walls / (perimeter H)"),
             "broken_bonds": variable("time", np.asarray(rows["broken"], np.int32), "1",
                                      "bonds broken so far"),
             **outflow_variables(rows, height, height_volume, h0, variable),
             **{k: variable((), val, unit, doc) for k, (val, unit, doc) in summary.items()},
             **snaps.variables(variable)},
            coords={"time": variable("time", t, "s", "time"),
                    "axis": ("axis", np.array(["x", "y", "z"]),
                             {"long_name": "axis", "units": "1"})},
            attrs=provenance(scene, law, time.perf_counter() - t_start, status=status,
                             particles=system.n_particles, bonds=system.n_bonds,
                             initial_height_m=h0, cup_area_m2=area,
                             cup_perimeter_m=perimeter, bulk_density_kg_m3=density,
                             uniaxial_strain_factor=factor, time_step_s=dt,
                             critical_time_step_s=crit, steps=sim.step_count,
                             mass_scaling=s, elastic_settlement_m=(
                                 pp.elastic_column_settlement(density, g, h0, equilibrium)
                                 if equilibrium > 0 else float("nan")),
                             vtk_files=process.json_list(snaps.files),
                             **outlet_attrs(orifice, catch),
                             **process.volumetric_attrs(bulk, vol_info)))

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        sample(sim)
        sim.run(n_steps, max(1, n_steps // run_cfg["samples"]), sample, dt_estimate=crit)
        reporter.advance(n_steps, f"{system.n_particles} particles, {system.n_bonds} bonds, "
                                  f"{n_steps} steps of {dt:.3g} s")
    return kept.path



def flow_summary(law, t, height, height_pred, wall_shear, window, h0, density, g, factor, pp):
    """The window's ε̇ (measured and exact), the viscosities of the module docstring."""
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
from tibpm.scenes.runner import SceneRunner  # noqa: E402  (the declaration, last)

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, force_terms, run)
