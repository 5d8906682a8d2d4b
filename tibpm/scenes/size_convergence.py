"""Scene ``size_convergence``: the oscillating compression test at several resolutions.

One sample volume V ≈ N·d³ is built at each resolution (N particles of diameter d, m, given by
``run.particles`` and ``run.diameters``; N counts every particle, the two plate layers
included) and tested as in ``oscillatory_shear`` with ``mode = "compression"``: bottom plate
layer fixed, top plate layer moved along z as ε(t) = ε₀ sin ωt, periodic in x and y (uniaxial
strain), at one low ω (rad/s) with the quasi-static mass scaling. The law is elastic
(``elastic``, or ``burgers`` with μ_m = μ_k = ∞), so the sample's modulus σ/ε = E′ (Pa) is one
number per resolution.

* ``packing.kind = "cubic"``: spacing d, cells of :func:`cubic_cells`; the bottom and top z
  layers are the plates. With area-matched bonds (πR_b² = L²) the analytic modulus is
  k·⟨πR_b²/L²⟩ = k (k = k_m), the value the error is taken against.
* ``packing.kind = "random"``: a cubic box of volume N·(π/6)d³/φ (= N·d³ at φ = π/6, the
  default), so it holds exactly N particles; plates are the particles within d of the bottom
  and top. No closed form: ``modulus_analytic`` is NaN and the record gives the convergence
  with resolution and a Richardson estimate of the limit (:func:`richardson`).

Measured convergence: results/size_convergence.md.
"""

from __future__ import annotations

import copy
import math
import time

import numpy as np

from tibpm.scenes.schema import PLATE_RUN_SCHEMA, Scene, SceneError, Spec
from tibpm.scenes import build as common
from tibpm.scenes.rheometer_slab import Rheometer, build_slab, fit
from tibpm.scenes.runner import SceneRunner

NAME = "size_convergence"
RUN_SCHEMA = {
    "particles": Spec("ints", "nominal particle counts, plates included", ge=8),
    "diameters": Spec("floats", "particle diameter of each resolution", "m", gt=0),
    "omega": Spec("float", "angular frequency of the test", "rad/s", gt=0),
    "strain_amplitude": Spec("float", "strain amplitude ε₀", gt=0, lt=0.1),
    "seeds": Spec("int", "random packings per resolution (packing.seed, packing.seed + 1, …)",
                  ge=1),
    "method": Spec("str", "dynamic: the oscillating run; static: the slab's static network "
                          "solve (the β the elastic runs measure within 0.1 %, no Taichi)",
                   choices=("dynamic", "static")),
    **PLATE_RUN_SCHEMA,
}
DEFAULTS = common.packaged_defaults(NAME)
DERIVED_PACKING_KEYS = ("cells", "radius", "box")


def elastic_modulus(scene: Scene) -> float | None:
    """The law's modulus [Pa] when it is a plain spring at every ω (k of the elastic law, k_m
    of a Burgers law with μ_m = μ_k = inf), else None."""
    from tibpm.laws import make_law

    return make_law(scene.law_name, scene.law_params).elastic_modulus()


def check(scene: Scene):
    common.check_time(scene)
    common.refuse_gravity(scene, "this scene runs without gravity")
    common.refuse_volumetric(scene, "this scene takes no volumetric term")
    run = scene["run"]
    if len(run["particles"]) != len(run["diameters"]):
        raise SceneError(f"run.diameters = {run['diameters']}: expected one diameter per entry "
                         f"of run.particles = {run['particles']}")
    if run["periods"] - run["skip_periods"] < 1.0:
        raise SceneError(f"run.periods = {run['periods']}: must exceed run.skip_periods "
                         f"= {run['skip_periods']} by at least one whole period")
    pk = scene["packing"]
    if pk["kind"] not in ("cubic", "random"):
        raise SceneError(f"packing.kind = {pk['kind']!r}: expected 'cubic' or 'random'")
    for key in DERIVED_PACKING_KEYS:
        if key in pk:
            raise SceneError(f"packing.{key} = {pk[key]!r}: set by run.particles and "
                             "run.diameters in this scene; leave it out")
    if pk["kind"] == "random" and "solid_fraction" not in pk:
        raise SceneError("packing.solid_fraction: required for packing.kind = 'random'")
    if elastic_modulus(scene) is None:
        raise SceneError(f"law.name = {scene.law_name!r}: this scene needs an elastic bond "
                         "(law 'elastic', or 'burgers' with mu_m = inf and mu_k = inf)")
    if pk["kind"] == "cubic" and run.get("seeds", 1) > 1:
        raise SceneError(f"run.seeds = {run['seeds']}: a cubic lattice has no seed; give "
                         "packing.kind = 'random' or run.seeds = 1")
    for n, d in zip(run["particles"], run["diameters"]):
        if pk["kind"] == "cubic" and cubic_cells(n)[2] < 3:
            raise SceneError(f"run.particles = {n}: a cubic lattice needs at least 3 layers")
    common.check_scene_networks(scene)


def resolution_networks(scene: Scene) -> list:
    """The smallest resolution's slab held by its plates (:data:`tibpm.scenes.build.
    NETWORKS_OF_RUNNER`): the resolutions share φ and λ, so one floppy is all floppy, and the
    largest slab's eigenfrequencies take 30 s at load (measured, 1688 particles)."""
    n, d = min(zip(scene["run"]["particles"], scene["run"]["diameters"]))
    return [(f"run.particles = {n}", build_slab(resolution_scene(scene, n, d))[0],
             (common.PLATE_BOTTOM, common.PLATE_TOP), False)]


common.NETWORKS_OF_RUNNER["size_convergence"] = resolution_networks


def describe_terms(scene: Scene) -> list[str]:
    return common.describe_terms(scene, (1, 2), (True, True, False))


# ----------------------------------------------------------------------------- resolutions
def cubic_cells(n: int) -> list[int]:
    """(nx, ny, nz) with nx = ny = round(n^(1/3)), nz = round(n/nx²): nx·ny·nz ≈ n (172 →
    6×6×5 = 180, 666 → 9×9×8 = 648, 1688 → 12×12×12 = 1728)."""
    nx = max(1, int(round(n ** (1.0 / 3.0))))
    return [nx, nx, max(1, int(round(n / nx ** 2)))]


def resolution_scene(scene: Scene, n: int, d: float, seed_offset: int = 0) -> Scene:
    """A copy of ``scene`` with the packing of one resolution (its seed ``packing.seed`` +
    ``seed_offset``) and the rheometer's run keys."""
    sections = copy.deepcopy(scene.sections)
    pk = sections["packing"]
    pk["radius"] = 0.5 * d
    if pk["kind"] == "random":
        pk["seed"] = pk.get("seed", 0) + seed_offset
    if pk["kind"] == "cubic":
        pk["cells"] = cubic_cells(n)
    else:
        side = (n * math.pi / 6.0 * d ** 3 / pk["solid_fraction"]) ** (1.0 / 3.0)
        pk["box"] = [side, side, side]
    sections["run"] = dict(sections["run"], mode="compression", omega=[scene["run"]["omega"]])
    sub = Scene(scene.runner, scene.description, sections, scene.source, scene.law_name,
                scene.law_params)
    return sub


def richardson(h, m) -> tuple[float, float, float]:
    """(limit with the observed order, observed order p, first-order limit) from the three
    finest (smallest h) of resolutions h with values m; NaN where undefined.

    With M(h) = M∞ + C·h^p (h = d), the observed order p solves (M₁−M₂)/(M₂−M₃) =
    (h₁^p−h₂^p)/(h₂^p−h₃^p) over the three finest; the limit follows from the two finest, as
    does the first-order estimate (p = 1)."""
    h, m = np.asarray(h, float), np.asarray(m, float)
    order = np.argsort(h)[::-1]
    h, m = h[order], m[order]
    nan = float("nan")
    if len(h) < 2:
        return nan, nan, nan
    h2, h3, m2, m3 = h[-2], h[-1], m[-2], m[-1]
    first = float((h2 * m3 - h3 * m2) / (h2 - h3))
    if len(h) < 3:
        return nan, nan, first
    h1, m1 = h[-3], m[-3]
    if (m1 - m2) * (m2 - m3) <= 0 or m2 == m3:
        return nan, nan, first
    ratio = (m1 - m2) / (m2 - m3)

    def g(p):
        return (h1 ** p - h2 ** p) / (h2 ** p - h3 ** p) - ratio

    lo, hi = 1e-3, 20.0
    if g(lo) * g(hi) > 0:
        return nan, nan, first
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(lo) * g(mid) <= 0:
            hi = mid
        else:
            lo = mid
    p = 0.5 * (lo + hi)
    return limit_at_order(h, m, p), float(p), first


def limit_at_order(h, m, p: float) -> float:
    """M∞ = M₃ − (M₂ − M₃) h₃^p/(h₂^p − h₃^p) from the two finest of ``h`` (values ``m``) at
    order ``p`` (linear in ``m``: the limit of each seed at the mean's order averages to the
    mean's limit); NaN where p is."""
    h, m = np.asarray(h, float), np.asarray(m, float)
    order = np.argsort(h)[::-1]
    (h2, h3), (m2, m3) = h[order][-2:], m[order][-2:]
    if not math.isfinite(p):
        return float("nan")
    return float(m3 - (m2 - m3) * h3 ** p / (h2 ** p - h3 ** p))


def measure_static(sub: Scene, system, h: float, area: float, k: float) -> dict:
    """The static network solve of the slab in compression (σ/ε = k β, no run)."""
    from tibpm.scenes.rheometer_slab import static_slab_response

    beta = static_slab_response(system, h, area, 2, common.bond_flags(sub)).modulus
    nan = float("nan")
    return {"modulus": k * float(beta), "loss": 0.0, "residual": 0.0, "inertia": 0.0,
            "mass_scaling": 1.0, "time_step": nan, "steps": 0, "omega1": nan}


def measure_one(scene: Scene, n: int, d: float, seed_offset: int = 0,
                checkpoints=None) -> dict:
    """Build one resolution (one seed) and run the compression test (or its static solve,
    ``run.method = "static"``); a dict of its results. checkpoints: a SceneCheckpoints
    (tibpm.scenes.checkpoints) that checkpoints inside the run, or None."""
    t0 = time.perf_counter()
    sub = resolution_scene(scene, n, d, seed_offset)
    system, h, area = build_slab(sub)
    k = elastic_modulus(scene)
    common_row = {"particles": system.n_particles, "particles_nominal": n, "diameter": d,
                  "bonds": system.n_bonds, "free_particles": int(np.sum(system.group == 0)),
                  "plate_distance": h, "plate_area": area,
                  "analytic": k * float(np.mean(np.pi * system.bond_radius ** 2
                                                / system.rest_length ** 2))
                  if scene["packing"]["kind"] == "cubic" else float("nan")}
    if scene["run"].get("method", "dynamic") == "static":
        row = measure_static(sub, system, h, area, k)
    else:
        row = measure_dynamic(sub, system, h, area, k, checkpoints)
    return {**common_row, **row, "wall": time.perf_counter() - t0}


def measure_dynamic(sub: Scene, system, h: float, area: float, k: float,
                    checkpoints=None) -> dict:
    """The oscillating compression run of one built resolution (checkpoints: as
    :func:`measure_one`)."""
    law = common.scene_bond_law(sub)
    rheo = Rheometer(sub, system, h, area, law)
    rheo.checkpoints = checkpoints
    omega = sub["run"]["omega"][0]
    # the mass scaling wants the sample modulus: the cubic lattice's k⟨πR_b²/L²⟩ as a guess
    beta_guess = float(np.mean(np.pi * system.bond_radius ** 2 / system.rest_length ** 2))
    res = rheo.measure(omega, beta_guess * k)
    storage, loss, resid = fit(res, omega, sub["run"], [])
    return {"modulus": storage + res["inertia_correction"], "loss": loss, "residual": resid,
            "inertia": res["inertia_correction"], "mass_scaling": res["mass_scaling"],
            "time_step": res["time_step"], "steps": res["steps"], "omega1": res["omega1"]}


def run(scene: Scene, out_dir, progress: bool = True, echo=print, checkpoints=None):
    """Run every resolution; write ``OUT/NAME.nc`` (NAME: the scene's name); return its path.
    When the run stops early the resolutions done are written, marked partial, and the
    exception is raised with its ``record_path``. checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (phases: each seed of each
    resolution; inside each dynamic run, too; its ``resumed`` state is where the run goes on
    from)."""
    from tibpm.analysis.ensembles import interval_text
    from tibpm.io.record import KeptRecord, record_path

    t_start = time.perf_counter()
    run_cfg = scene["run"]
    pairs = list(zip(run_cfg["particles"], run_cfg["diameters"]))
    seeds = run_cfg.get("seeds", 1)
    reporter = common.Progress(seeds * sum(n for n, _ in pairs), progress)
    resumed = checkpoints.resumed if checkpoints is not None else None
    rows = list(resumed["rows"]) if resumed else []
    seed_rows = list(resumed["phase"].get("seed_rows", [])) if resumed else []
    records = []

    def dataset(status):
        records.append(make_record(scene, rows, status, time.perf_counter() - t_start))
        return records[-1]

    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        for i, (n, d) in enumerate(pairs):
            if i < len(rows):
                continue
            for k in range(len(seed_rows), seeds):
                if checkpoints is not None:   # the seeds done of this resolution
                    checkpoints.phase_done({"seed_rows": seed_rows}, rows)
                seed_rows.append(measure_one(scene, n, d, k, checkpoints))
            row = ensemble_row(seed_rows)
            seed_rows = []
            rows.append(row)
            if math.isfinite(row["analytic"]):
                err = f"error {(row['modulus'] / row['analytic'] - 1) * 100:.4f} %"
            else:
                err = "no closed form"
            reporter.advance(n * seeds, f"N = {row['particles']:.0f} (d = {d * 1e3:.4g} mm, "
                                f"{row['bonds']:.0f} bonds, {seeds} seed(s)): σ/ε = "
                                f"{interval_text(row['modulus'], row['modulus_ci95'])} Pa, "
                                f"{err}, {row['steps']:.0f} steps, {row['wall']:.1f} s")
    if checkpoints is not None:
        checkpoints.finished()
    if echo is not None:
        echo(table(records[-1]))
    return kept.path


def ensemble_row(seed_rows: list) -> dict:
    """One resolution's row from its seeds' rows: each number's mean over the seeds (wall:
    the sum), ``modulus_seeds`` (each seed's σ/ε, Pa) and ``modulus_ci95`` (the 95 % interval
    half-width of the mean, Student t; NaN with one seed)."""
    from tibpm.analysis.ensembles import mean_interval

    row = {key: float(np.mean([r[key] for r in seed_rows])) for key in seed_rows[0]}
    row["wall"] = float(sum(r["wall"] for r in seed_rows))
    row["modulus_seeds"] = [r["modulus"] for r in seed_rows]
    row["modulus_ci95"] = mean_interval(row["modulus_seeds"])[1]
    return row


def add_ensemble(record, rows, order: float):
    """The seeds' variables: σ/ε per seed, the interval at each resolution and that of the
    limit (each seed's limit at the means' observed order; Student t over the seeds)."""
    from tibpm.analysis.ensembles import mean_interval
    from tibpm.io.record import column

    seeds = np.array([r["modulus_seeds"] for r in rows], float).reshape(len(rows), -1)
    d = column(rows, "diameter")
    per_seed = [limit_at_order(d, seeds[:, k], order) if len(rows) > 1 else float("nan")
                for k in range(seeds.shape[1])]
    record.add("modulus_per_seed", ("particles", "seed"), seeds, "Pa",
               "sample modulus σ/ε of each random packing (seed packing.seed + index)")
    record.add("modulus_ci95", "particles", column(rows, "modulus_ci95"), "Pa",
               "half-width of the 95 % confidence interval of the mean σ/ε over the seeds "
               "(Student t)")
    record.add("modulus_limit_per_seed", "seed", np.array(per_seed), "Pa",
               "each seed's Richardson limit at the means' observed order")
    record.add("modulus_limit_ci95", (), mean_interval(per_seed)[1], "Pa",
               "half-width of the 95 % confidence interval of the Richardson limit over the "
               "seeds (Student t)")


def make_record(scene, rows, status, wall):
    """The Dataset of the resolutions done (dim particles, ``rows`` from :func:`measure_one`):
    moduli (Pa) and run figures per resolution, their changes (dim step) and the Richardson
    limits."""
    from tibpm.io.record import RecordBuilder, column

    def per(key):
        return column(rows, key)

    mod, ana = per("modulus"), per("analytic")
    err = np.where(np.isfinite(ana), np.abs(mod - ana) / np.where(ana != 0, ana, 1), np.nan) \
        if rows else np.zeros(0)
    limit, order, first = richardson(per("diameter"), mod) if rows else (np.nan,) * 3
    dim = "particles"
    record = RecordBuilder(scene)
    record.add("modulus", dim, mod, "Pa", "sample modulus σ/ε (uniaxial strain, E′ of the fit, "
               "inertia added back, or the static solve; mean over the seeds)")
    record.add("modulus_analytic", dim, ana, "Pa", "analytic modulus k·⟨πR_b²/L²⟩ of the cubic "
               "lattice (NaN: no closed form)")
    record.add("relative_error", dim, err, "1", "|σ/ε − analytic| / analytic")
    record.add("loss_modulus", dim, per("loss"), "Pa",
               "loss modulus E″ of the fit (0 for an elastic bond)")
    record.add("bonds", dim, per("bonds"), "1", "number of bonds")
    record.add("particles_nominal", dim, per("particles_nominal"), "1",
               "nominal particle count asked for")
    record.add("free_particles", dim, per("free_particles"), "1",
               "particles between the plates (not prescribed)")
    record.add("diameter", dim, per("diameter"), "m", "particle diameter d")
    record.add("plate_distance", dim, per("plate_distance"), "m",
               "distance H between the plate layers")
    record.add("plate_area", dim, per("plate_area"), "m2", "periodic cell area A")
    record.add("wall_time", dim, per("wall"), "s",
               "wall time of the resolution (build, compile and run)")
    record.add("steps", dim, per("steps"), "1", "time steps of the run")
    record.add("time_step", dim, per("time_step"), "s", "time step Δt")
    record.add("mass_scaling", dim, per("mass_scaling"), "1", "density scaling factor S")
    record.add("lowest_eigenfrequency", dim, per("omega1"), "rad/s",
               "target lowest eigenfrequency ω₁ of the mass-scaled sample")
    record.add("inertia_correction", dim, per("inertia"), "Pa",
               "sample inertia ω² Σ m ζ² H/A added to σ/ε")
    record.add("fit_residual", dim, per("residual"), "1",
               "rms fit residual over stress amplitude")
    record.add("modulus_change", "step", np.diff(mod) if len(rows) > 1 else np.zeros(0), "Pa",
               "change of σ/ε from one resolution to the next finer")
    record.add("modulus_limit", (), limit, "Pa", "Richardson estimate of σ/ε at d → 0 "
               "(observed order, three finest resolutions)")
    record.add("richardson_order", (), order, "1", "observed order p of M(d) = M∞ + C d^p")
    record.add("modulus_limit_first_order", (), first, "Pa", "Richardson estimate of σ/ε at "
               "d → 0 assuming order 1 (two finest)")
    record.add("law_modulus", (), elastic_modulus(scene), "Pa", "bond law modulus (k or k_m)")
    if rows:
        add_ensemble(record, rows, order)
    record.add_coord(dim, per("particles").astype(int) if rows else np.zeros(0, int), "1",
                     "number of particles, plates included")
    return record.dataset(status, wall, packing=scene["packing"]["kind"],
                          omega_rad_s=scene["run"]["omega"], seeds=scene["run"].get("seeds", 1),
                          method=scene["run"].get("method", "dynamic"))


def table(ds) -> str:
    """Plain-text table of a size_convergence record (what ``tibpm analyze`` prints)."""
    from tibpm.analysis.record_views import size_convergence_table

    return size_convergence_table(ds)


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"echo", "checkpoints"})
