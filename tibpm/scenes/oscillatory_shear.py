"""Scene ``oscillatory_shear``: the oscillatory rheometer, G′ and G″ (Pa) over a frequency sweep.

A slab of bonded particles between a bottom plate layer held fixed and a top plate layer moved
as γ(t) = γ₀ sin ωt along x (``mode = "shear"``) or along z (``mode = "compression"``, giving
E′, E″), periodic in x and y, the plates' rotations held. The stress is σ(t) = −F_top/A (Pa;
F_top the bond forces on the top plate, A the periodic cell area), the strain γ = u_top/H (H,
m: the distance between the plate layers); G′, G″ are fitted over whole periods.

Checked against the law's G*_law(ω): the record holds G*_sim, G*_law, the slab's micro–macro
factor β and |G*_sim/β − G*_law|/|G*_law|. β is the static β of the slab's bond-network solve
(``run.beta_method = "static"``, no run) or G′/k of an elastic run of the same packing
(``"elastic"``, :func:`measure_beta`; the two agree to 4e-5 on the default slab).
For each ω (rad/s) the masses are scaled by S so that the first standing wave between the
plates, ω₁ = (π/H)·√(β_s|G*_law(ω)|/ρ_eff), sits at ``run.quasi_static_ratio`` × ω (β_s the
static β of the slab's bond-network solve, :mod:`tibpm.mechanics.network_solver`: no run
needed, so every frequency can start at once). With ``run.inertia_correction`` the sample's
own inertia, ω² S (Σ_p m_p |ψ_p|² + I_p |ϑ_p|²) H/A (ψ_p, ϑ_p: particle p's displacement and
rotation in the static response to a unit plate displacement; ρω²H²/3 in the continuum), is
added back to G′, leaving an error of order (ω/ω₁)⁴. With ``run.mass_scaling = false`` (the
real density, through the resonances) the record adds the inertia predictions of
:func:`inertia_predictions`. Keys: docs/scenes.md; β and inertia: docs/engine.md; measured
errors: results/rheometer_error.md.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tibpm.scenes.schema import PLATE_RUN_SCHEMA, Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes.rheometer_slab import PLATE_BOTTOM, PLATE_TOP, Rheometer, build_slab, fit, fit_window
from tibpm.scenes.runner import SceneRunner

NAME = "oscillatory_shear"
#: run.beta_method: "static", the static β of the slab's bond-network solve (no run); "elastic",
#: G′/k of an elastic run of the packing (:func:`measure_beta`)
BETA_METHODS = ("static", "elastic")
RUN_SCHEMA = {
    "mode": Spec("str", "plate motion", choices=("shear", "compression")),
    "omega": Spec("floats", "angular frequencies of the sweep", "rad/s", gt=0),
    "strain_amplitude": Spec("float", "strain amplitude γ₀ (above about 0.01 the response is "
                                      "nonlinear: see harmonic_ratio_3, _5)", gt=0, le=1.0),
    **PLATE_RUN_SCHEMA,
    "beta_method": Spec("str", "where β comes from: static (the slab's bond-network solve, "
                               "no run) or elastic (an elastic run of the same packing at "
                               "beta_reference_omega)", choices=BETA_METHODS),
    "beta_reference_omega": Spec("float", "frequency of the elastic β run (beta_method = "
                                          "'elastic')", "rad/s", gt=0),
    "mass_scaling": Spec("bool", "scale the density so that ω₁ = quasi_static_ratio × ω "
                                 "(false: the real density, no inertia correction; compare "
                                 "with the record's *_wave and *_lattice moduli)"),
}
DEFAULTS = common.packaged_defaults(NAME)


def check(scene: Scene):
    common.check_packing(scene, (True, True, False))
    common.check_time(scene)
    vol = scene.sections.get("volumetric", {})
    if "poisson_ratio" in vol:
        raise SceneError(f"volumetric.poisson_ratio = {vol['poisson_ratio']}: the rheometer's "
                         "slab is no bulk sample; give volumetric.bulk_modulus (Pa), e.g. the "
                         "K that periodic_cell finds for the packing")
    common.refuse_gravity(scene, "the rheometer runs without gravity (its mass scaling "
                                 "changes with ω, and the plates hold the sample)")
    run = scene["run"]
    if run["periods"] - run["skip_periods"] < 1.0:
        raise SceneError(f"run.periods = {run['periods']}: must exceed run.skip_periods "
                         f"= {run['skip_periods']} by at least one whole period")
    if run["mode"] == "shear" and not scene["bonds"].get("tangential", True):
        raise SceneError("bonds.tangential = false: shear needs tangential bond forces "
                         "(a bonded lattice has no shear stiffness without them)")
    pk = scene["packing"]
    if pk["kind"] != "random" and pk["cells"][2] < 3:
        raise SceneError(f"packing.cells = {pk['cells']}: need at least 3 layers along z "
                         "(two plates and the sample)")
    check_slab(scene)


def check_slab(scene: Scene):
    """The slab's bonded network (refused when floppy, warned about when nearly so) and the
    step budget of every frequency and of the β run, before any simulation work."""
    from tibpm.scenes.rheometer_slab import check_step_budget, slab_standing_wave

    system, h, area = build_slab(scene)
    try:
        beta, wave = slab_standing_wave(scene, system, h, area)
    except SceneError:   # a slab without stiffness: a floppy network says why first
        common.check_network(scene, system, (PLATE_BOTTOM, PLATE_TOP))
        raise
    common.check_network(scene, system, (PLATE_BOTTOM, PLATE_TOP), wave)
    check_step_budget(scene, system, h, area, common.scene_bond_law(scene), beta)


def describe_terms(scene: Scene) -> list[str]:
    return common.describe_terms(scene, (PLATE_BOTTOM, PLATE_TOP), (True, True, False))


# ----------------------------------------------------------------------------- building
def bulk_factor(scene: Scene, axis: int) -> float:
    """The bulk factor the slab's interior carries waves with: C55 (simple shear xz, axis 0)
    or C33 (uniaxial strain zz, axis 2) per unit law modulus of the scene's packing made fully
    periodic (the static homogenisation of tibpm.mechanics.network_solver)."""
    from tibpm.mechanics.network_solver import homogenise

    c = homogenise(common.periodic_bulk(scene), **common.bond_flags(scene))
    return float(c[4, 4] if axis == 0 else c[2, 2])


#: above this many particles the record's exact-lattice prediction is left out (NaN): its
#: sparse complex factorisation grows faster than the sample
LATTICE_MAX_PARTICLES = 1000


def inertia_predictions(scene: Scene, system, h, area, axis, beta, omegas, g_law, scales):
    """Predicted apparent moduli σ_top/(u₀/H) (Pa, complex, (n_ω,)) of the runs, inertia
    included, at the density each run used (S × the built one; ``scales`` (n_ω,)): "wave",
    the standing wave of the continuum layer of tibpm.mechanics.layer_wave with the bulk
    factor, the sample density, the plate-side mass and the measured slab ``beta`` (its
    boundary layer; the lattice dispersion (kL)²/24 is not corrected); "lattice", the exact
    linear response of this packing (tibpm.mechanics.network_solver, every bond's stiffness ×
    G*_law(ω), the particles' masses and moments of inertia; NaN above
    :data:`LATTICE_MAX_PARTICLES`). Compare with G*_sim without the inertia correction."""
    from tibpm.mechanics.network_solver import bond_operators, slab_response
    from tibpm.mechanics.layer_wave import slab_wave_modulus

    flags = common.bond_flags(scene)
    bulk = bulk_factor(scene, axis)
    density = float(system.mass.sum() / np.prod(system.box_size))
    free_mass = float(system.mass[system.group == 0].sum())
    ops = bond_operators(system, **flags)
    wave, lattice = [], []
    for w, g, s in zip(omegas, g_law, scales):
        wave.append(complex(slab_wave_modulus(g, w, s * density, h, area, s * free_mass,
                                              beta, bulk)))
        if system.n_particles > LATTICE_MAX_PARTICLES:
            lattice.append(complex(np.nan, np.nan))
            continue
        lattice.append(slab_response(system, PLATE_BOTTOM, PLATE_TOP, axis, h, area,
                                     law_modulus=g, omega=float(w), mass=s * system.mass,
                                     inertia=s * system.inertia, ops=ops).modulus)
    return {"wave": np.array(wave, complex), "lattice": np.array(lattice, complex),
            "bulk_factor": bulk, "density": density}


def harmonic_ratios(result, omega, run, taus) -> tuple[float, float]:
    """(I₃/I₁, I₅/I₁) of the stress over the fitted window (tibpm.analysis.harmonics)."""
    from tibpm.analysis.harmonics import harmonic_intensities

    i = harmonic_intensities(result["time"], result["stress"], omega, fit_window(omega, run),
                             relaxation_times=taus)
    return float(i[3] / i[1]), float(i[5] / i[1])


#: (periods, skipped periods) of the elastic β run, whatever ``run.periods`` says: an elastic
#: run's free modes never decay, so more periods do not help it (a real-density sweep asks
#: for many periods to let its start-up die out)
BETA_WINDOW = (3.0, 1.0)
#: largest strain amplitude of the β run: β is the small-strain (linear) factor, also when the
#: sweep itself runs at a large amplitude
BETA_MAX_STRAIN = 1.0e-3


def measure_beta(scene: Scene, system, h, area, progress=None) -> tuple[float, float]:
    """β = G′_sim/k of an elastic run (k = 1 MPa) of the same packing at
    ``run.beta_reference_omega``, quasi-static (mass scaling from the static β), over
    :data:`BETA_WINDOW`, at a strain amplitude of at most :data:`BETA_MAX_STRAIN`; returns
    (β, wall time s)."""
    import dataclasses

    from tibpm.laws import make_law

    t0 = time.perf_counter()
    scene = dataclasses.replace(scene, sections={**scene.sections, "run": {
        **scene["run"], "periods": BETA_WINDOW[0], "skip_periods": BETA_WINDOW[1],
        "strain_amplitude": min(scene["run"]["strain_amplitude"], BETA_MAX_STRAIN)}})
    k_ref = 1.0e6
    # the bonds' β: without the volumetric term, whose share is elastic and its own
    rheo = Rheometer(scene, system, h, area, make_law("elastic", {"k": k_ref}),
                     volumetric=False)
    run = scene["run"]
    omega = run["beta_reference_omega"]
    # the static β sets the mass scaling: the quasi-static ratio holds as asked in one run
    res = rheo.measure(omega, rheo.static_beta * k_ref, every_step=True, mass_scaling=True)
    g1, _, _ = fit(res, omega, run, [])
    return (g1 + res["inertia_correction"]) / k_ref, time.perf_counter() - t0


# keys that :func:`shared_setup` does not depend on: a distributed sweep that splits
# run.omega across tasks measures β once, in a task of its own beside the frequencies
# (:func:`measure` needs no β), and hands it to every record
SHARED_ACROSS = ("run.omega",)


_COST_CACHE: dict = {}


def shared_key(scene: Scene) -> tuple:
    """What identifies a scene up to the keys of SHARED_ACROSS (its built Rheometer, its
    cost estimate's slab and stable step are the same for every such scene)."""
    sections = {**scene.sections, "run": {k: v for k, v in scene["run"].items()
                                          if f"run.{k}" not in SHARED_ACROSS}}
    return (NAME, repr(sections), repr(scene.law_params))


def task_cost(scene: Scene) -> float:
    """The steps the scene's frequencies will take (the bonds' stable step at each ω's mass
    scaling, as :meth:`Rheometer.measure` sets it; a volumetric term's limit left out): an
    estimate by which a distributed sweep starts its dearest tasks first. The slab, its
    static β and the stable-step eigenvalue are kept for scenes equal up to SHARED_ACROSS."""
    from tibpm.mechanics.stable_dt import scaled_critical_time_step
    from tibpm.scenes.rheometer_slab import (effective_density, mass_scale, slab_axis, static_slab_response,
                            steps_in_period)

    run = scene["run"]
    key = shared_key(scene)
    if key not in _COST_CACHE:
        _COST_CACHE.clear()
        system, h, area = build_slab(scene)
        flags = common.bond_flags(scene)
        beta = static_slab_response(system, h, area, slab_axis(scene), flags).modulus
        law = common.scene_bond_law(scene)
        _COST_CACHE[key] = (h, effective_density(system, h, area), beta, law,
                            scaled_critical_time_step(system, law, **flags, prescribed_groups=(
                                PLATE_BOTTOM, PLATE_TOP)))
    h, density_eff, beta, law, dt_of_scale = _COST_CACHE[key]
    omegas = np.asarray(run["omega"], float)
    steps = 0.0
    for w, g in zip(omegas, law.complex_modulus(omegas)):
        s = mass_scale(run, float(w), beta * abs(g), h, density_eff,
                       not run.get("mass_scaling", True))[0]
        steps += run["periods"] * steps_in_period(scene, float(w), dt_of_scale(s))
    return float(steps)


def static_beta(scene: Scene, system, h, area) -> tuple[float, float]:
    """(β, wall time s) of the slab's static bond-network solve (the β of ``run.beta_method =
    "static"``; :func:`tibpm.scenes.rheometer_slab.static_slab_response`)."""
    from tibpm.scenes.rheometer_slab import slab_axis, static_slab_response

    t0 = time.perf_counter()
    beta = float(static_slab_response(system, h, area, slab_axis(scene),
                                      common.bond_flags(scene)).modulus)
    return beta, time.perf_counter() - t0


def find_beta(scene: Scene, system, h, area, rheo: Rheometer | None = None):
    """(β, wall time s) as ``run.beta_method`` says: the static solve (``rheo``'s, when one is
    given: it holds it already) or the elastic run (:func:`measure_beta`)."""
    if scene["run"].get("beta_method", "static") != "static":
        return measure_beta(scene, system, h, area)
    if rheo is not None:
        return rheo.static_beta, rheo.static_wall
    return static_beta(scene, system, h, area)


def shared_setup(scene: Scene) -> dict:
    """What every frequency of the sweep shares: β and its wall time (s), as :func:`run`
    takes them in ``shared`` (a distributed sweep finds them once for all frequencies)."""
    system, h, area = build_slab(scene)
    beta, beta_wall = find_beta(scene, system, h, area)
    return {"beta": beta, "beta_wall_time": beta_wall}


def cached_rheometer(scene: Scene, system, h, area, law, cache: dict | None):
    """The scene's :class:`Rheometer`, built once (its kernels take seconds) and kept in
    ``cache`` (a dict the caller keeps between runs in one process, e.g. a dask worker) for
    later runs of the same scene up to ``SHARED_ACROSS``. Every measurement resets it."""
    if cache is None:
        return Rheometer(scene, system, h, area, law)
    key = shared_key(scene)
    if key not in cache:
        cache.clear()   # one at a time: each holds Taichi fields
        cache[key] = Rheometer(scene, system, h, area, law)
    return cache[key]


def measure_frequency(rheo: Rheometer, omega: float, g_law: complex, taus) -> dict:
    """One frequency ω (rad/s) on ``rheo``, mass-scaled with the static β × |G*_law(ω)|
    (Pa): the run's series and settings (:meth:`Rheometer.measure`) with the fitted storage
    and loss moduli (Pa, not divided by β; the storage one with the inertia correction), fit
    residual, harmonic ratios, the static β and the wall time (s). Needs no measured β."""
    t0 = time.perf_counter()
    run_cfg = rheo.scene["run"]
    res = rheo.measure(omega, rheo.static_beta * abs(g_law))
    gp, gpp, resid = fit(res, omega, run_cfg, taus)
    i3, i5 = harmonic_ratios(res, omega, run_cfg, taus)
    res.update(storage=gp + res["inertia_correction"], loss=gpp, residual=resid,
               harmonic_3=i3, harmonic_5=i5, static_beta=rheo.static_beta,
               wall=time.perf_counter() - t0)
    return res


def measure(scene: Scene, cache: dict | None = None) -> list[dict]:
    """Every frequency of ``run.omega`` (:func:`measure_frequency`), as :func:`run` takes them
    in ``measured``: a distributed sweep runs these while another worker measures β."""
    system, h, area = build_slab(scene)
    law = common.scene_bond_law(scene)
    omegas = np.asarray(scene["run"]["omega"], float)
    rheo = cached_rheometer(scene, system, h, area, law, cache)
    rheo.checkpoints = None   # a cached one may keep an earlier run's
    return [measure_frequency(rheo, float(w), g, law.relaxation_times())
            for w, g in zip(omegas, law.complex_modulus(omegas))]


def run(scene: Scene, out_dir, progress: bool = True, echo=print, shared: dict | None = None,
        cache: dict | None = None, measured: list | None = None, checkpoints=None):
    """Run the sweep; write ``OUT/NAME.nc`` (NAME: the scene's name); return its path. When the
    run stops early (instability in the β run or a frequency, Ctrl-C) the record of what was
    done is written, marked partial, and the exception is raised with its ``record_path``.
    shared: the result of :func:`shared_setup` for this scene (β is then not measured again);
    cache: see :func:`cached_rheometer`; measured: the result of :func:`measure` for this
    scene (the frequencies are then not run again, only recorded); checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (phases: the β run, each frequency;
    its ``resumed`` state, when given, is where the run goes on from)."""
    from tibpm.io.record import KeptRecord, record_path

    t_start = time.perf_counter()
    run_cfg = scene["run"]
    omegas = np.asarray(run_cfg["omega"], float)
    sym = "G" if run_cfg["mode"] == "shear" else "E"
    system, h, area = build_slab(scene)
    law = common.scene_bond_law(scene)
    taus = law.relaxation_times()
    g_law = law.complex_modulus(omegas)
    reporter = common.Progress(len(omegas) + 1, progress)
    resumed = checkpoints.resumed if checkpoints is not None else None
    rows = list(resumed["rows"]) if resumed else []
    beta, beta_wall = ((resumed["phase"]["beta"], resumed["phase"]["beta_wall_time"])
                       if resumed else (float("nan"), 0.0))

    elastic = run_cfg.get("beta_method", "static") != "static"

    def dataset(status):
        if status != "complete" and not math.isfinite(beta) and elastic:
            status = status.replace(": ", ": in the elastic β run: ", 1)
        done = len(rows)
        predicted = None
        if done and math.isfinite(beta):
            try:
                predicted = inertia_predictions(scene, system, h, area,
                                                0 if run_cfg["mode"] == "shear" else 2, beta,
                                                omegas[:done], g_law[:done],
                                                [r["mass_scaling"] for r in rows])
            except Exception as exc:  # the measured rows are written whatever happens here
                status += f"; inertia predictions not recorded: {type(exc).__name__}: {exc}"
        return make_record(scene, law, rows, omegas[:done], g_law[:done], beta, beta_wall,
                           system, h, area, status, time.perf_counter() - t_start, predicted)

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        rheo = None
        if measured is None:
            rheo = cached_rheometer(scene, system, h, area, law, cache)
            rheo.checkpoints = checkpoints   # inside each frequency, too
        if resumed is None:
            beta, beta_wall = (find_beta(scene, system, h, area, rheo) if shared is None
                               else (shared["beta"], shared["beta_wall_time"]))
        how = "elastic run" if elastic else "static network solve"
        reporter.advance(1, f"micro-macro factor β = {beta:.6g} ({how}, "
                            f"{system.n_particles} particles, {system.n_bonds} bonds)")
        if measured is not None and len(measured) != len(omegas):
            raise SceneError(f"measured: {len(measured)} frequencies for the scene's "
                             f"{len(omegas)} (run.omega = {list(omegas)})")
        sweep_frequencies(rheo, omegas, g_law, taus, beta, rows, measured, checkpoints,
                          {"beta": beta, "beta_wall_time": beta_wall}, reporter, sym)
    if checkpoints is not None:
        checkpoints.finished()
    if echo is not None:
        from tibpm.analysis.record_summary import moduli_table
        from tibpm.io.record import dask_unimported, load_record

        with dask_unimported():
            echo(moduli_table(load_record(kept.path)))
    return kept.path


def sweep_frequencies(rheo, omegas, g_law, taus, beta, rows: list, measured, checkpoints,
                      phase: dict, reporter, sym: str):
    """Append to ``rows`` each frequency of ``omegas`` (rad/s) not yet in it: measured by
    ``rheo`` (:func:`measure_frequency`), or taken from ``measured``; a checkpoint's phase
    (``phase``: β and its wall time) before each, and a progress line with the error against
    ``g_law`` (Pa, the law's G* at ``omegas``) after it."""
    for n, omega in enumerate(omegas):
        if checkpoints is not None:
            counted = measured is None   # the rheometer's batches count their steps
            last = rows[-1] if rows and not counted else {"steps": 0, "time": [0.0]}
            checkpoints.phase_done(phase, rows, last["steps"], last["time"][-1])
        if n < len(rows):
            res = rows[n]
        else:
            res = (measure_frequency(rheo, float(omega), g_law[n], taus)
                   if measured is None else measured[n])
            rows.append(res)
        gp, gpp = res["storage"], res["loss"]
        err = abs(complex(gp, gpp) / beta - g_law[n]) / abs(g_law[n])
        reporter.advance(1, f"ω = {omega:9.4g} rad/s: {sym}′ = {gp / beta:10.5g} Pa, "
                            f"{sym}″ = {gpp / beta:10.5g} Pa (÷β), error {err * 100:6.3f} %")


def make_record(scene, law, rows, omegas, g_law, beta, beta_wall, system, h, area, status,
                wall, predicted=None):
    """The sweep's Dataset: per frequency (dim omega, ``rows`` from :func:`measure_frequency`)
    the moduli (Pa), the run's figures, the inertia predictions when given, and the sampled
    signals (dims omega, sample; plate force also plate, axis)."""
    from tibpm.io.record import RecordBuilder

    mode = scene["run"]["mode"]
    sym = ("G", "shear") if mode == "shear" else ("E", "uniaxial-strain")
    record = RecordBuilder(scene, law)
    method = scene["run"].get("beta_method", "static")
    add_moduli(record, rows, g_law, beta, sym, method)
    add_run_figures(record, rows, omegas)
    add_predictions(record, predicted, sym)
    add_signals(record, rows)
    record.add_coord("omega", omegas, "rad/s", "angular frequency")
    record.add_labels("plate", ["bottom", "top"], "plate")
    record.add_labels("axis", ["x", "y", "z"], "Cartesian axis")
    return record.dataset(status, wall, mode=mode, particles=system.n_particles,
                          bonds=system.n_bonds, plate_distance_m=h, plate_area_m2=area,
                          beta_wall_time_s=beta_wall, beta_method=method)


BETA_WORDS = {"static": "static network solve", "elastic": "elastic run"}


def add_moduli(record, rows, g_law, beta, sym, method="static"):
    """Simulated and law moduli (Pa) per frequency, their error, β (found by ``method``, one
    of :data:`BETA_METHODS`) and the static β."""
    from tibpm.io.record import column

    gp, gpp = column(rows, "storage"), column(rows, "loss")
    g_sim = (gp + 1j * gpp) / beta if rows else np.zeros(0, complex)
    err = np.abs(g_sim - g_law) / np.abs(g_law) if rows else np.zeros(0)
    record.add("storage_modulus", "omega", gp, "Pa", f"simulated storage modulus {sym[0]}′ "
               f"({sym[1]}) of the bonded sample")
    record.add("loss_modulus", "omega", gpp, "Pa", f"simulated loss modulus {sym[0]}″ "
               f"({sym[1]}) of the bonded sample")
    record.add("storage_modulus_law", "omega", g_law.real, "Pa",
               "storage modulus of the bond law (analytic)")
    record.add("loss_modulus_law", "omega", g_law.imag, "Pa",
               "loss modulus of the bond law (analytic)")
    record.add("relative_error", "omega", err, "1", "|G*_sim/β − G*_law| / |G*_law|")
    record.add("micro_macro_factor", (), beta, "1",
               f"micro-macro factor β = G_sim/G_law ({BETA_WORDS[method]})")
    record.add("static_micro_macro_factor", (), rows[0]["static_beta"] if rows else np.nan, "1",
               "static β of the slab's linear bond-network solve (sets the mass scaling)")


def add_run_figures(record, rows, omegas):
    """Per frequency: mass scaling, time steps (s), steps, ω₁ (rad/s), inertia correction."""
    from tibpm.io.record import column

    def per(key):
        return column(rows, key)

    record.add("mass_scaling", "omega", per("mass_scaling"), "1",
               "density scaling factor S of the run")
    record.add("time_step", "omega", per("time_step"), "s", "time step Δt")
    record.add("critical_time_step", "omega", per("critical_time_step"), "s",
               "stable time-step estimate (no safety factor)")
    record.add("steps", "omega", per("steps"), "1", "time steps of the run")
    record.add("steps_per_period", "omega", per("steps_per_period"), "1",
               "time steps per period")
    record.add("lowest_eigenfrequency", "omega", per("omega1"), "rad/s",
               "estimated lowest eigenfrequency ω₁ of the mass-scaled sample")
    record.add("omega_over_eigenfrequency", "omega",
               omegas / per("omega1") if rows else np.zeros(0), "1",
               "ω/ω₁: inertia error is of order (ω/ω₁)²")
    record.add("inertia_correction", "omega", per("inertia_correction"), "Pa",
               "sample inertia ω² Σ m ψ² H/A (static mode ψ) added to the storage modulus "
               "(0 when switched off)")


def add_signals(record, rows):
    """Harmonic ratios, fit residual and wall time (s) per frequency; the sampled time (s),
    strain, stress (Pa) and plate forces (N), NaN-padded to the longest frequency."""
    from tibpm.io.record import column

    n_s = max((len(r["time"]) for r in rows), default=0)

    def series(key, empty_shape=()):
        # empty_shape: the trailing shape when no frequency finished (the record of a run
        # that failed at its first frequency is still written)
        shape = rows[0][key].shape[1:] if rows else empty_shape
        out = np.full((len(rows), n_s) + shape, np.nan)
        for n, r in enumerate(rows):
            out[n, :len(r[key])] = r[key]
        return out

    record.add("harmonic_ratio_3", "omega", column(rows, "harmonic_3"), "1",
               "third-harmonic intensity of the stress over the first, I₃/I₁ (fitted window; "
               "nonlinearity)")
    record.add("harmonic_ratio_5", "omega", column(rows, "harmonic_5"), "1",
               "fifth-harmonic intensity of the stress over the first, I₅/I₁")
    record.add("fit_residual", "omega", column(rows, "residual"), "1",
               "rms fit residual over stress amplitude")
    record.add("wall_time", "omega", column(rows, "wall"), "s", "wall time of the frequency")
    record.add("time", ("omega", "sample"), series("time"), "s", "time")
    record.add("strain", ("omega", "sample"), series("strain"), "1",
               "imposed strain γ(t) (shear) or ε(t) (compression)")
    record.add("stress", ("omega", "sample"), series("stress"), "Pa",
               "plate stress σ(t) = −F_top/A_plate (against strain: the Lissajous loop)")
    record.add("plate_force", ("omega", "sample", "plate", "axis"),
               series("plate_force", (2, 3)), "N", "sum of the bond forces on each plate (the "
               "negative of the force the plate's drive exerts on the sample)")


def add_predictions(record, predicted, sym):
    """The inertia predictions (see :func:`inertia_predictions`); none without them."""
    if predicted is None:
        return
    wave, lattice = predicted["wave"], predicted["lattice"]
    what = (f"apparent {sym[0]}* = σ_top/(u₀/H) with the sample's inertia at the run's density "
            "(compare with the measured modulus minus inertia_correction): ")
    wave_doc = what + "continuum standing wave, bulk factor × law, tibpm.mechanics.layer_wave"
    lattice_doc = what + "exact linear response of the packing, tibpm.mechanics.network_solver"
    record.add("storage_modulus_wave", "omega", wave.real, "Pa", "storage part of the " + wave_doc)
    record.add("loss_modulus_wave", "omega", wave.imag, "Pa", "loss part of the " + wave_doc)
    record.add("storage_modulus_lattice", "omega", lattice.real, "Pa",
               "storage part of the " + lattice_doc)
    record.add("loss_modulus_lattice", "omega", lattice.imag, "Pa",
               "loss part of the " + lattice_doc)
    record.add("bulk_micro_macro_factor", (), predicted["bulk_factor"], "1",
               "bulk factor of the packing made fully periodic (C55 in shear, C33 in "
               "compression, per unit law modulus)")
    record.add("sample_density", (), predicted["density"], "kg/m^3",
               "particle mass over box volume, before mass scaling")


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"echo", "shared", "measured", "cache", "checkpoints"},
                     shared_across=SHARED_ACROSS, shared_setup=shared_setup,
                     task_cost=task_cost, measure=measure)
