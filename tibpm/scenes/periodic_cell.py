"""Scene ``periodic_cell``: a bonded packing in a fully periodic cell under homogeneous
deformation — the material's own micro–macro factors and G*(ω), with no plates.

The cell H(t) = (I + E(t)) H0 deforms by a prescribed displacement gradient E(t) = ε₀ sin ωt · P
(:class:`tibpm.engine.cell.DeformingCell`: particles carried affinely, so no wave starts
anywhere); the stress is the bond virial σ = (1/V) Σ f_i ⊗ d (Pa). The modes P (simple shear,
volumetric, uniaxial strain) and the factor each gives: :func:`static_factors`.

``run.mode = "static"``: the three modes with an elastic bond of ``K_REF`` (the scene's [law] is
not used) at ``run.static_omega`` (rad/s), giving the factors per unit law modulus
(``shear_factor``, ``bulk_factor``, ``uniaxial_strain_factor``, ``poisson_ratio``), checked
against the static homogenisation oracle of the same packing (tibpm.mechanics.network_solver,
``*_oracle``), and the coordination number. ``run.mode = "oscillatory"``: simple shear at each
``run.omega`` (rad/s) with the scene's law, the bulk material's G′ and G″ (Pa,
``storage_modulus``, ``loss_modulus``) checked against the law's G* and the oracle's C66 ×
G*_law (by the correspondence principle the same, to the cell's inertia). The masses are scaled
to keep the non-affine fluctuations quasi-static (:meth:`CellRun.measure`); transients are
fitted out over whole periods after ``run.skip_periods``. Factors measured on several packings:
results/bulk_factors.md.
"""

from __future__ import annotations

import math
import time

import numpy as np

from tibpm.scenes.schema import OSCILLATION_RUN_SCHEMA, Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes.runner import SceneRunner

NAME = "periodic_cell"
PERIODIC = (True, True, True)
K_REF = 1.0e6   # Pa: the elastic bond of the static modes (the factors are per unit modulus)
MODES = {"simple_shear": ((0, 1),), "volumetric": ((0, 0), (1, 1), (2, 2)),
         "uniaxial_strain": ((2, 2),)}
RUN_SCHEMA = {
    "mode": Spec("str", "static factors or oscillatory shear", choices=("static", "oscillatory")),
    "omega": Spec("floats", "angular frequencies of the oscillatory sweep", "rad/s", gt=0),
    "static_omega": Spec("float", "frequency of the static modes' elastic runs", "rad/s", gt=0),
    "strain_amplitude": Spec("float", "strain amplitude ε₀ of every mode", gt=0, le=0.1),
    **OSCILLATION_RUN_SCHEMA,
}
DEFAULTS = common.packaged_defaults(NAME)


def check(scene: Scene):
    common.check_packing(scene, PERIODIC)
    common.check_time(scene)
    common.refuse_gravity(scene, "the periodic cell has no gravity")
    run = scene["run"]
    vol = scene.sections.get("volumetric", {})
    if run["mode"] != "static" and "poisson_ratio" in vol:
        raise SceneError(f"volumetric.poisson_ratio = {vol['poisson_ratio']}: a target ν needs "
                         "the elastic reference of run.mode = \"static\"; give "
                         "volumetric.bulk_modulus (Pa) for the oscillatory mode")
    if run["skip_periods"] + 1 > run["periods"] + 1e-9:
        raise SceneError(f"run.periods = {run['periods']}: at least one whole period after "
                         f"run.skip_periods = {run['skip_periods']}")
    system = build_cell_system(scene)
    common.check_network(scene, system)
    check_step_budget(scene, system)   # a bulk law the term cannot take stops in there
    if run["mode"] == "static" and scene.sections.get("volumetric_law") \
            and scene.sections.get("volumetric"):
        raise SceneError(f"[volumetric_law] name = {scene['volumetric_law']['name']!r} with "
                         "run.mode = \"static\": the static factors are elastic (an elastic "
                         "reference bond; the oracle takes one K), where a bulk law has none; "
                         "run.mode = \"oscillatory\" measures the cell with it, or give "
                         "volumetric.bulk_modulus (Pa) for the static factors")


def check_step_budget(scene: Scene, system):
    """Refuse, at load, a run whose steps per period exceed ``run.max_steps_per_period`` at
    the quasi-static mass scaling (the step :meth:`CellRun.measure` takes: the bonds' and the
    [volumetric] term's together), naming what sets Δt: the term, with its share of the ω² the
    step sees, when it shortens Δt over 2× (:func:`~tibpm.scenes.rheometer_slab.term_cause`),
    else the law's arm and the integrator that would not be limited by it."""
    from tibpm.mechanics.stable_dt import critical_time_step, extra_eigenvalue
    from tibpm.scenes.rheometer_slab import budget_message, step_cause, steps_in_period, \
        term_cause

    run, flags = scene["run"], common.bond_flags(scene)
    law = scene_law(scene)
    if run["mode"] == "static":
        cases = [(float(run["static_omega"]), K_REF,
                  f"run.static_omega = {run['static_omega']:g} rad/s (the static modes)")]
    else:
        cases = [(float(w), float(abs(law.complex_modulus(float(w)))), "")
                 for w in run["omega"]]
    term, info = common.volumetric_term(scene, system, K_REF, flags)
    restoring = term.linear_restoring(system) if term is not None else None
    lam_min = None
    for omega, modulus, what in cases:
        if lam_min is None:
            lam_min = lowest_eigenvalue(system, flags)
        scaled = system.scale_density(lam_min * modulus / (run["quasi_static_ratio"] * omega) ** 2)
        dt_bonds = critical_time_step(scaled, law, **flags)
        dt = dt_bonds if restoring is None else min(
            dt_bonds, critical_time_step(scaled, law, **flags, extra=restoring))
        steps = steps_in_period(scene, omega, dt)
        if steps <= run["max_steps_per_period"]:
            continue
        cause = ""
        if restoring is not None:
            words = (f"the [volumetric] term ({info['volumetric_kind']}, K = "
                     f"{info['volumetric_bulk_modulus']:.4g} Pa)")
            term_omega2 = extra_eigenvalue(scaled, restoring, **flags,
                                           prescribed=np.zeros(system.n_particles, bool))
            cause = term_cause(words, term_omega2, dt_bonds, dt)
        other_steps = None
        if not cause and not what and law.integrator in ("trapezoidal", "exponential"):
            other = type(law)(law.params, "exponential" if law.integrator == "trapezoidal"
                              else "trapezoidal")
            other_steps = steps_in_period(scene, omega, critical_time_step(scaled, other,
                                                                           **flags))
        raise SceneError(budget_message(scene, omega, steps, cause or step_cause(law, dt),
                                        other_steps, what))


def describe_terms(scene: Scene) -> list[str]:
    from tibpm.engine.catalog import compiled_terms
    from tibpm.engine.cell import DeformingCell

    f = common.bond_flags(scene)
    terms = []
    if scene.sections.get("volumetric"):
        terms.append(common.volumetric_term(scene, build_cell_system(scene), K_REF, f)[0])
    return compiled_terms(scene_law(scene), f["alpha"], f["tangential"], f["moments"],
                          (), terms, PERIODIC, DeformingCell({0: _sine((0, 1), 1.0, 1.0)}))


def scene_law(scene: Scene):
    """The bond law a run takes: elastic K_REF in the static mode, else the scene's."""
    from tibpm.laws import make_law

    if scene["run"]["mode"] == "static":
        return make_law("elastic", {"k": K_REF})
    return common.scene_bond_law(scene)


def build_cell_system(scene: Scene):
    """The scene's packing, fully periodic, bonded (its cells as given)."""
    return common.periodic_bulk(scene, min_cells=1)


def lowest_eigenvalue(system, flags) -> float:
    """λ_min (1/(s²·Pa)) of M⁻¹K per unit law modulus, rigid translations (and floppy modes,
    below 1e-9 of the largest) left out: the cell's lowest eigenfrequency is √(λ_min k)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from tibpm.mechanics.network_solver import bond_operators

    k = bond_operators(system, **flags).stiffness.tocsc()
    m = np.repeat(np.stack([system.mass, system.inertia], 1), 3, axis=1).ravel()
    mass = sp.diags(m).tocsc()
    scale = float(np.max(k.diagonal() / m))
    count = 24   # a lattice has floppy modes (gear-like rotations: 15 on a 4³ cubic cell)
    while True:
        if 2 * count >= k.shape[0]:
            import scipy.linalg

            vals = scipy.linalg.eigh(k.toarray(), np.diag(m), eigvals_only=True)
        else:
            # a fixed start vector: ARPACK's own is random, and λ_min (so the mass scaling)
            # would differ in its last bits from run to run
            v0 = np.random.default_rng(0).standard_normal(k.shape[0])
            vals = spla.eigsh(k, k=count, M=mass, sigma=-1e-6 * scale, which="LM", v0=v0,
                              return_eigenvectors=False)
        stiff = np.sort(vals[vals > 1e-9 * scale])
        if len(stiff):
            return float(stiff[0])
        if 2 * count >= k.shape[0]:
            raise SceneError("the bonded packing has no stiff mode: check bonds.lambda")
        count *= 2


def _sine(entry, amplitude, omega):
    from tibpm.engine import Motion

    amp = [0.0, 0.0, 0.0]
    amp[entry[1]] = amplitude
    return Motion(amplitude=tuple(amp), omega=omega)


class CellRun:
    """One periodic packing and a law on Taichi; :meth:`measure` runs one mode at one ω."""

    #: a SceneCheckpoints (tibpm.scenes.checkpoints) that checkpoints inside each run, or None
    checkpoints = None

    def __init__(self, scene: Scene, system, law, volumetric=None):
        from tibpm.engine import DeformingCell, Simulation
        from tibpm.mechanics.stable_dt import critical_time_step

        self.scene, self.system, self.law = scene, system, law
        self.flags = common.bond_flags(scene)
        self.critical = lambda s: critical_time_step(s, law, **self.flags)
        self.cell, self.volumetric = DeformingCell({}), volumetric
        extra = [volumetric] if volumetric is not None else []
        self.sim = Simulation(system, law, scene["time"]["safety_factor"]
                              * self.critical(system), space=self.cell, terms=extra,
                              **self.flags)
        self.lambda_min = lowest_eigenvalue(system, self.flags)

    def stress(self, sim) -> np.ndarray:
        """The cell's virial stress (3, 3) Pa: the bonds' and the volumetric term's."""
        out = self.cell.stress(sim)
        if self.volumetric is not None:
            out = out + self.volumetric.virial(sim) / abs(np.linalg.det(self.cell.matrix()))
        return out

    def measure(self, mode: str, omega: float, modulus: float) -> dict:
        """Mode ``mode`` (a key of MODES) as ε₀ sin ωt; modulus: |G*_law(ω)| (Pa, sets the
        mass scaling). Returns the times (s), the virial stress (n, 3, 3) Pa and the run's
        numbers.

        The affine motion is imposed, so only the non-affine fluctuations (the lattice's
        particle rotations, a random packing's relaxation) carry inertia: the masses are scaled
        by S so that the cell's lowest eigenfrequency √(λ_min |G*_law(ω)|/S) (λ_min of M⁻¹K per
        unit law modulus at the real density) sits at ``run.quasi_static_ratio`` × ω, which
        bounds the error by (ω/ω₁)² of the fluctuations' share."""
        run, sim, system = self.scene["run"], self.sim, self.system
        omega1 = run["quasi_static_ratio"] * omega
        scale = self.lambda_min * modulus / omega1 ** 2
        scaled = system.scale_density(scale)
        sim.set_masses(scaled.mass, scaled.inertia)
        dt_crit = min(self.critical(scaled), sim.term_stable_dt())
        period = 2 * math.pi / omega
        spp = run["samples_per_period"]
        dt = self.scene["time"]["safety_factor"] * dt_crit
        steps_per_period = max(spp, int(math.ceil(period / dt / spp)) * spp)
        if steps_per_period > run["max_steps_per_period"]:
            raise SceneError(
                f"run.max_steps_per_period = {run['max_steps_per_period']}: ω = {omega} rad/s "
                f"needs {steps_per_period} steps per period at the quasi-static mass scaling")
        sim.set_dt(period / steps_per_period)
        self.cell.set_rows({a: _sine((a, b), run["strain_amplitude"], omega)
                            for a, b in MODES[mode]})
        sim.reset()
        every = steps_per_period // spp
        times, stress = [], []

        def sample(s):
            times.append(s.time)
            stress.append(self.stress(s))

        n = int(round(run["periods"] * spp)) * every
        if self.checkpoints is None:   # launched as the checkpointed run is
            from tibpm.scenes.checkpoints import aligned_check_every

            sim.run(n, every, sample, aligned_check_every(every), dt_crit)
        else:
            self.checkpoints.run_batches(sim, n, every, sample,
                                         {"times": times, "stress": stress},
                                         {"mode": mode, "omega": omega}, dt_estimate=dt_crit)
        return {"time": np.array(times), "stress": np.array(stress), "mass_scaling": scale,
                "time_step": sim.dt, "steps": n, "omega1": omega1}


def fit_amplitude(result, omega, run, taus=()):
    """A function: a stress series (n,) Pa of ``result``'s samples -> (in-phase, out-of-phase
    part per unit strain amplitude, rms residual / amplitude) over the whole periods after
    ``run.skip_periods`` (tibpm.analysis.oscillation.fit_moduli)."""
    from tibpm.analysis.oscillation import fit_moduli
    from tibpm.scenes.rheometer_slab import fit_window

    return lambda series: fit_moduli(result["time"], series, omega, run["strain_amplitude"],
                                     taus, window=fit_window(omega, run))


def static_factors(cell_run: CellRun, omega: float, out: dict | None = None,
                   mode_done=None) -> dict:
    """The four factors per unit law modulus from the three modes' elastic runs:

    - simple shear, P = e_x e_yᵀ: σ_xy (symmetric part) / γ = C66, the shear factor;
    - volumetric, P = I: (tr σ/3)/(3ε) = K = Σ_{a,b ≤ 3} C_ab/9, the bulk factor;
    - uniaxial strain, P = e_z e_zᵀ: σ_zz/ε = C33, the uniaxial-strain factor; the lateral
      stress gives the Poisson ratio of uniaxial stress along a box axis, ν = C13/(C13 + C33),
      C13 the mean of σ_xx, σ_yy over ε (so the cubic lattice's is 0).

    out: the factors of modes already run (a resumed run's; their ``MODE_steps`` mark them
    done), filled in place; mode_done: called with ``out`` before each mode still to run."""
    run = cell_run.scene["run"]
    out = {} if out is None else out
    for mode in MODES:
        if f"{mode}_steps" in out:
            continue
        if mode_done is not None:
            mode_done(out)
        res = cell_run.measure(mode, omega, K_REF)
        fit = fit_amplitude(res, omega, run)
        s = res["stress"] / K_REF
        if mode == "simple_shear":
            out["shear_factor"] = fit(0.5 * (s[:, 0, 1] + s[:, 1, 0]))[0]
        elif mode == "volumetric":
            out["bulk_factor"] = fit(np.trace(s, axis1=1, axis2=2) / 3)[0] / 3
        else:
            axial = fit(s[:, 2, 2])[0]
            lateral = fit(0.5 * (s[:, 0, 0] + s[:, 1, 1]))[0]
            out["uniaxial_strain_factor"] = axial
            out["poisson_ratio"] = lateral / (lateral + axial)
        out[f"{mode}_steps"] = res["steps"]
    return out


def oracle_factors(system, flags, bulk_ratio: float = 0.0, weights: str = "lps") -> dict:
    """The static homogenisation of the same packing, the components the cell measures (with
    a volumetric term of K = ``bulk_ratio`` × k when given; ``weights`` as in
    :func:`tibpm.mechanics.network_solver.homogenise`)."""
    from tibpm.mechanics.network_solver import homogenise

    c = homogenise(system, **flags, bulk_ratio=bulk_ratio, volumetric_weights=weights)
    lateral = 0.5 * (c[0, 2] + c[1, 2])
    return {"shear_factor": float(c[5, 5]), "bulk_factor": float(c[:3, :3].sum() / 9),
            "uniaxial_strain_factor": float(c[2, 2]),
            "poisson_ratio": float(lateral / (lateral + c[2, 2]))}


def oscillatory_bulk_modulus(scene: Scene, omega: float) -> dict:
    """The cell's complex bulk modulus K*_cell = (tr σ/3)/(3 ε₀) (Pa) under a volumetric strain
    ε₀ sin ωt (``omega`` rad/s) with the scene's law and [volumetric] term, beside the bonds'
    share (the oracle's bulk factor × G*_law(ω), Pa): keys ``bulk_modulus``, ``bonds``,
    ``residual`` (the fit's, relative), ``steps``, ``wall_time_s``."""
    t0 = time.perf_counter()
    system = build_cell_system(scene)
    flags = common.bond_flags(scene)
    law = scene_law(scene)
    term, _ = common.volumetric_term(scene, system, K_REF, flags)
    g_law = law.complex_modulus(omega)
    res = CellRun(scene, system, law, term).measure("volumetric", omega, abs(g_law))
    taus = law.relaxation_times() + (term.bulk_law.relaxation_times()
                                     if hasattr(term, "bulk_law") else [])
    mean = np.trace(res["stress"], axis1=1, axis2=2) / 3
    kp, kpp, resid = fit_amplitude(res, omega, scene["run"], taus)(mean)
    return {"bulk_modulus": (kp + 1j * kpp) / 3, "residual": resid, "steps": res["steps"],
            "bonds": oracle_factors(system, flags)["bulk_factor"] * g_law,
            "wall_time_s": time.perf_counter() - t0}


LONG_NAMES = {
    "shear_factor": "simple-shear factor C66 = σ_xy/(k γ) per unit law modulus",
    "bulk_factor": "bulk factor K = (tr σ/3)/(3 ε k) per unit law modulus",
    "uniaxial_strain_factor": "uniaxial-strain factor C33 = σ_zz/(k ε) per unit law modulus",
    "poisson_ratio": "Poisson ratio C13/(C13 + C33) of uniaxial stress along a box axis"}


def run(scene: Scene, out_dir, progress: bool = True, echo=print, checkpoints=None):
    """Run the scene's mode; write ``OUT/NAME.nc``; return its path (a partial record is kept
    when the run stops early). checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (phases: each mode of the static
    mode, each frequency of the oscillatory one; inside each, too; its ``resumed`` state is
    where the run goes on from)."""
    from tibpm.io.record import KeptRecord, RecordBuilder, record_path

    t_start = time.perf_counter()
    run_cfg = scene["run"]
    system = build_cell_system(scene)
    flags = common.bond_flags(scene)
    static = run_cfg["mode"] == "static"
    term, vinfo = common.volumetric_term(scene, system, K_REF, flags)
    vol_cfg = scene.sections.get("volumetric", {})
    weights = ("nodal" if vol_cfg.get("kind", "nodal") == "nodal"
               else vol_cfg.get("weights", "lps"))
    oracle = oracle_factors(system, flags, vinfo.get("volumetric_bulk_modulus", 0.0) / K_REF
                            if static else 0.0, weights)
    coordination = float(np.mean(system.coordination()))
    law = scene_law(scene)
    omegas = np.asarray(run_cfg["omega"], float)
    g_law = law.complex_modulus(omegas)
    resumed = checkpoints.resumed if checkpoints is not None else None
    done: dict = dict(resumed["phase"].get("done", {})) if resumed else {}
    rows: list = list(resumed["rows"]) if resumed else []

    def dataset(status):
        record = RecordBuilder(scene, law)
        add_oracle(record, oracle, coordination, vinfo)
        if static:
            for k, v in done.items():
                record.add(k, (), v, "1", LONG_NAMES.get(k, k.replace("_", " ")))
        elif rows:
            add_sweep(record, rows, omegas[:len(rows)], g_law[:len(rows)],
                      oracle["shear_factor"])
        return record.dataset(status, time.perf_counter() - t_start,
                              particles=system.n_particles, bonds=system.n_bonds,
                              mode=run_cfg["mode"])

    reporter = common.Progress(3 if static else len(omegas), progress)
    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        cell_run = CellRun(scene, system, law, term)
        cell_run.checkpoints = checkpoints

        def phase_done(out=None):
            if checkpoints is not None:
                checkpoints.phase_done({"done": dict(done if out is None else out)}, rows)

        if static:
            static_factors(cell_run, run_cfg["static_omega"], done, phase_done)
            reporter.advance(3, ", ".join(f"{k} = {done[k]:.6g} (oracle {oracle[k]:.6g})"
                                          for k in oracle))
        else:
            taus = law.relaxation_times()
            for n, omega in enumerate(omegas):
                if n < len(rows):
                    continue
                phase_done()
                res = cell_run.measure("simple_shear", float(omega), abs(g_law[n]))
                shear = 0.5 * (res["stress"][:, 0, 1] + res["stress"][:, 1, 0])
                gp, gpp, resid = fit_amplitude(res, float(omega), run_cfg, taus)(shear)
                res.update(storage=gp, loss=gpp, residual=resid)
                rows.append(res)
                reporter.advance(1, f"ω = {omega:9.4g} rad/s: G′ = {gp:10.5g} Pa, "
                                    f"G″ = {gpp:10.5g} Pa")
    if checkpoints is not None:
        checkpoints.finished()
    return kept.path


def add_oracle(record, oracle: dict, coordination: float, vinfo: dict):
    """The static homogenisation oracle's factors (per unit bond modulus), the mean
    coordination and the volumetric term's K (Pa) and target ν when there is one."""
    for k, v in oracle.items():
        record.add(f"{k}_oracle", (), v, "1", "static homogenisation oracle: " + LONG_NAMES[k])
    record.add("coordination_number", (), coordination, "1", "mean bonds per particle")
    if vinfo:
        record.add("volumetric_bulk_modulus", (), vinfo["volumetric_bulk_modulus"], "Pa",
                   f"bulk modulus K of the {vinfo['volumetric_kind']} volumetric term")
        if "poisson_ratio_target" in vinfo:
            record.add("poisson_ratio_target", (), vinfo["poisson_ratio_target"], "1",
                       "the [volumetric] target ν")


def add_sweep(record, rows, omegas, g_law, shear_factor: float):
    """Per frequency (dim omega, rad/s): the cell's G′, G″ (Pa) beside the law's and the
    oracle's C66 × law, their error and the run's figures."""
    from tibpm.io.record import column

    g_pred = shear_factor * g_law
    gp, gpp = column(rows, "storage", None), column(rows, "loss", None)
    record.add("storage_modulus", "omega", gp, "Pa", "G′ of the periodic cell")
    record.add("loss_modulus", "omega", gpp, "Pa", "G″ of the periodic cell")
    record.add("storage_modulus_law", "omega", g_law.real, "Pa", "law's G′")
    record.add("loss_modulus_law", "omega", g_law.imag, "Pa", "law's G″")
    record.add("storage_modulus_predicted", "omega", g_pred.real, "Pa",
               "C66 (oracle) × law's G′")
    record.add("loss_modulus_predicted", "omega", g_pred.imag, "Pa", "C66 (oracle) × law's G″")
    record.add("relative_error", "omega", np.abs(gp + 1j * gpp - g_pred) / np.abs(g_pred), "1",
               "|G*_cell − C66 G*_law|/|C66 G*_law|")
    record.add("fit_residual", "omega", column(rows, "residual", None), "1",
               "rms fit residual / amplitude")
    record.add("mass_scaling", "omega", column(rows, "mass_scaling", None), "1",
               "mass scaling S")
    record.add("time_step", "omega", column(rows, "time_step", None), "s", "Δt")
    record.add("steps", "omega", column(rows, "steps", None), "1", "steps run")
    record.add_coord("omega", omegas, "rad/s", "angular frequency")


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"echo", "checkpoints"})
