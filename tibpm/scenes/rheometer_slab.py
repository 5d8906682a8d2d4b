"""The rheometer pieces that the plate scenes share (``oscillatory_shear``,
``size_convergence``): the slab's static response (the slab between a bottom and a top plate
layer: :func:`tibpm.scenes.build.build_slab`), the mass-scaled oscillation at one frequency
(:class:`Rheometer`), and the fit of G′, G″ over whole periods.

The stress is σ(t) = −F_top/A_plate (F_top: the bond forces on the top plate, A_plate the
periodic cell area) and the strain γ = u_top/H (H: distance between the plate layers). The
mass scaling S puts the first standing wave between the plates, ω₁ = (π/H)·√(β|G*|/ρ_eff), at
``run.quasi_static_ratio`` × ω; the sample's leading-order inertia ω² Σ m ζ² H/A is returned so
that a runner may add it back (see :mod:`tibpm.scenes.oscillatory_shear`).
"""

from __future__ import annotations

import math

import numpy as np

from tibpm.scenes.schema import Scene, SceneError
from tibpm.mechanics.content_memo import ContentMemo, content_key
from tibpm.scenes import build as common
from tibpm.scenes.build import PLATE_BOTTOM, PLATE_TOP, build_slab  # noqa: F401 (the slab's)


#: the static responses by the content of the slab: each task of a frequency sweep checks and
#: runs the same slab
_STATIC_RESPONSES = ContentMemo()


def static_slab_response(system, h, area, axis, flags):
    """The slab's static response to a unit plate displacement (the linear bond-network solve
    of tibpm.mechanics.network_solver, plate rotations held): its ``modulus`` is the static β
    (σ_top/(U/H) per unit law modulus, no run needed), its ``mode_mass`` Σ m u² + I θ² (kg;
    u in m/m, θ in rad/m) the sample inertia that lowers G′ by ω² S × this × H/A to second
    order in ω."""
    from tibpm.mechanics.network_solver import slab_response

    key = content_key(system, h, area, axis, sorted(flags.items()))
    return _STATIC_RESPONSES.get(key, lambda: slab_response(system, PLATE_BOTTOM, PLATE_TOP,
                                                            axis, h, area, **flags))


def slab_axis(scene: Scene) -> int:
    """The plate's axis: 0 (x) in shear, 2 (z) in compression."""
    return 0 if scene["run"]["mode"] == "shear" else 2


def effective_density(system, h: float, area: float) -> float:
    """ρ_eff (kg/m³): the free particles' mass over the volume between the plate layers."""
    return float(system.mass[system.group == 0].sum() / (area * h))


def mass_scale(run: dict, omega: float, modulus_scale: float, h: float, density_eff: float,
               real_density: bool = False) -> tuple[float, float]:
    """(S, ω₁ rad/s): the mass scaling that puts the first standing wave between the plates,
    ω₁ = (π/H)·√(modulus_scale/(S ρ_eff)), at ``run.quasi_static_ratio`` × ω (modulus_scale:
    β|G*| Pa, h: H m, density_eff kg/m³); S = 1 and that ω₁ at the real density."""
    if real_density:
        return 1.0, math.pi / h * math.sqrt(modulus_scale / density_eff)
    omega1 = run["quasi_static_ratio"] * omega
    return modulus_scale * (math.pi / (h * omega1)) ** 2 / density_eff, omega1


def steps_in_period(scene: Scene, omega: float, dt_crit: float) -> int:
    """Steps per period at ω (rad/s) for a critical step ``dt_crit`` (s): the safety factor's
    Δt rounded down to a whole number of steps between the ``samples_per_period`` samples."""
    spp = scene["run"]["samples_per_period"]
    dt = scene["time"]["safety_factor"] * dt_crit
    return max(spp, int(math.ceil(2 * math.pi / omega / dt / spp)) * spp)


def step_cause(law, dt_crit: float) -> str:
    """Which part of ``law`` sets the stable step ``dt_crit`` (s): the arm (or spring) whose
    modulus, as the explicit step sees it (:func:`tibpm.laws.base.flip_stiffness`), carries
    the most of the law's, and its share."""
    from tibpm.laws.base import flip_stiffness

    arms = law.as_maxwell_arms()
    if arms is None:
        return f"the {law.name} law's stiffness at the step sets Δt"
    seen = flip_stiffness(arms["k"], arms["mu"], dt_crit, law.integrator)
    total = float(np.sum(seen)) + float(arms["k_e"])
    if len(seen) == 0 or arms["k_e"] >= float(np.max(seen)):
        return (f"the law's spring k_e = {arms['k_e']:.4g} Pa sets Δt "
                f"({arms['k_e'] / total * 100:.3g} % of the stiffness the step sees)")
    n = int(np.argmax(seen))
    k, mu = arms["k"][n], arms["mu"][n]
    how = ("its glassy stiffness k, which the trapezoidal update sees whatever τ is"
           if law.integrator == "trapezoidal" else "its stiffness at the step")
    return (f"law arm {n + 1} (k = {k:.4g} Pa, mu = {mu:.4g} Pa·s, τ = {mu / k:.3g} s) sets "
            f"Δt by {how}: {seen[n] / total * 100:.3g} % of the stiffness the step sees")


def budget_message(scene: Scene, omega: float, steps: int, cause: str,
                   other_steps: int | None = None, what: str = "") -> str:
    """The refusal of a frequency over ``run.max_steps_per_period``: the frequency asked, its
    steps per period and by how much they exceed the budget, ``cause`` (what sets Δt), and
    what would not be limited: the other integrator (``other_steps`` per period with it), a
    lower quasi-static ratio (the steps go as it)."""
    run, law = scene["run"], scene["law"]
    budget = run["max_steps_per_period"]
    text = (f"run.max_steps_per_period = {budget}: {what or f'ω = {omega:g} rad/s'} needs "
            f"{steps} steps per period, {steps / budget:.3g} × the budget; {cause}.")
    if other_steps is not None and other_steps < steps:
        other = "exponential" if law.get("integrator", "auto") == "trapezoidal" else "trapezoidal"
        fits = "within the budget" if other_steps <= budget else "still over the budget"
        text += (f" Not limited by it: law.integrator = '{other}' ({other_steps} steps per "
                 f"period, {fits}).")
    if not run.get("mass_scaling", True):
        text += " Or set run.mass_scaling = true (a denser sample takes a longer Δt), or"
    elif run["quasi_static_ratio"] * budget / steps > 1.0:   # the ratio must stay above 1
        q = run["quasi_static_ratio"]
        text += (f" Or lower run.quasi_static_ratio to {q * budget / steps:.3g} (now {q:g}; "
                 "the steps go as it, the inertia error as its inverse square), or")
    else:
        text += " Or"
    return text + f" raise run.max_steps_per_period to {steps}."


def slab_standing_wave(scene: Scene, system, h: float, area: float) -> tuple[float, float]:
    """(static β, ω₁ rad/s): the slab's static β and its first standing wave at unit law
    modulus (1 Pa) and the built density, (π/H)·√(β/ρ_eff); a slab whose bonds do not join
    its plates is refused."""
    beta = float(static_slab_response(system, h, area, slab_axis(scene),
                                      common.bond_flags(scene)).modulus)
    if not beta > 0:
        raise SceneError(f"the slab's static {scene['run']['mode']} modulus per unit law "
                         f"modulus is {beta:g}: it has no stiffness between the plates (a "
                         "packing whose bonds do not join them)")
    return beta, math.pi / h * math.sqrt(beta / effective_density(system, h, area))


def volumetric_restoring(scene: Scene, system):
    """(linear restoring force u -> f, its words) of the scene's [volumetric] term on the slab
    (:class:`tibpm.engine.terms.base.LinearStiffnessTerm`), or (None, "")."""
    term, info = common.volumetric_term(scene, system, 0.0, common.bond_flags(scene))
    if term is None:
        return None, ""
    return term.linear_restoring(system), (
        f"the [volumetric] term ({info['volumetric_kind']}, K = "
        f"{info['volumetric_bulk_modulus']:.4g} Pa)")


def term_cause(words: str, term_omega2: float, dt_bonds: float, dt: float) -> str:
    """What sets Δt when a term's ω² (1/s², mass-scaled) joins the bonds' (whose own step is
    ``dt_bonds`` s; together ``dt``): the term, with its share of the ω² the step sees and what
    would not be limited, when it shortens Δt by more than 2×; else empty."""
    if not dt < 0.5 * dt_bonds:
        return ""
    share = term_omega2 / (2.0 / dt) ** 2
    return (f"{words} sets Δt: {share * 100:.3g} % of the ω² the step sees, the bonds alone "
            f"would take a {dt_bonds / dt:.3g} × longer step (neither integrator changes it; a "
            "lower volumetric.bulk_modulus does)")


def check_step_budget(scene: Scene, system, h: float, area: float, law, static_beta: float):
    """Refuse, before any run, a scene whose frequencies (or elastic β run, when
    ``scene['run']`` has ``beta_reference_omega``) need more than ``run.max_steps_per_period``
    steps per period with the stable step of the bonds (and of the [volumetric] term, bar the
    β run, which runs without it) at each frequency's mass scaling, naming what sets Δt."""
    from tibpm.laws import make_law
    from tibpm.mechanics.stable_dt import extra_eigenvalue, scaled_critical_time_step

    run = scene["run"]
    flags = common.bond_flags(scene)
    kw = dict(**flags, prescribed_groups=(PLATE_BOTTOM, PLATE_TOP))
    restoring, words = volumetric_restoring(scene, system)
    term_omega2 = extra_eigenvalue(system, restoring, **flags, prescribed=np.isin(
        system.group, [PLATE_BOTTOM, PLATE_TOP]))
    density = effective_density(system, h, area)
    real = not run.get("mass_scaling", True)
    cases = [(float(w), law, static_beta * abs(g), real, "")
             for w, g in zip(run["omega"], law.complex_modulus(np.asarray(run["omega"], float)))]
    if "beta_reference_omega" in run and run.get("beta_method") != "static":
        w = float(run["beta_reference_omega"])
        cases.insert(0, (w, make_law("elastic", {"k": 1.0e6}), static_beta * 1.0e6, False,
                         f"the elastic β run at run.beta_reference_omega = {w:g} rad/s"))
    dt_of = {}
    for omega, case_law, modulus, real_density, what in cases:
        scale = mass_scale(run, omega, modulus, h, density, real_density)[0]
        extra = None if what else restoring
        if id(case_law) not in dt_of:
            bonds = scaled_critical_time_step(system, case_law, **kw)
            dt_of[id(case_law)] = (bonds, bonds if extra is None else
                                   scaled_critical_time_step(system, case_law, **kw,
                                                             extra=extra))
        dt = dt_of[id(case_law)][1](scale)
        steps = steps_in_period(scene, omega, dt)
        if steps <= run["max_steps_per_period"]:
            continue
        cause = term_cause(words, term_omega2 / scale, dt_of[id(case_law)][0](scale), dt)
        other_steps = None
        if case_law.integrator in ("trapezoidal", "exponential") and not what and not cause:
            other = type(case_law)(case_law.params, "exponential" if case_law.integrator ==
                                   "trapezoidal" else "trapezoidal")
            other_steps = steps_in_period(scene, omega, scaled_critical_time_step(
                system, other, **kw, extra=extra)(scale))
        raise SceneError(budget_message(scene, omega, steps,
                                        cause or step_cause(case_law, dt), other_steps, what))


class Rheometer:
    """One slab and its law on Taichi; :meth:`measure` runs one frequency."""

    #: a SceneCheckpoints (tibpm.scenes.checkpoints) that checkpoints inside a frequency, or
    #: None (one uninterrupted run)
    checkpoints = None

    def __init__(self, scene: Scene, system, h, area, law, volumetric: bool = True):
        """volumetric: build the scene's [volumetric] term (False: the bonds alone, as the
        elastic β run measures them)."""
        import time

        from tibpm.engine import GroupMotion, Simulation
        from tibpm.mechanics.stable_dt import scaled_critical_time_step

        self.scene, self.system, self.h, self.area, self.law = scene, system, h, area, law
        self.flags = common.bond_flags(scene)
        self.axis = slab_axis(scene)
        #: S -> the bonds' stable step (s) at mass scaling S: one power iteration per slab
        self.critical_of_scale = scaled_critical_time_step(
            system, law, prescribed_groups=(PLATE_BOTTOM, PLATE_TOP), **self.flags)
        dt0 = scene["time"]["safety_factor"] * self.critical_of_scale(1.0)
        term, self.volumetric_info = (common.volumetric_term(scene, system, 0.0, self.flags)
                                      if volumetric else (None, {}))
        self.sim = Simulation(system, law, dt0, motions={PLATE_BOTTOM: GroupMotion(),
                                                          PLATE_TOP: GroupMotion()},
                              terms=[term] if term is not None else [], **self.flags)
        self.density_eff = effective_density(system, h, area)
        t0 = time.perf_counter()
        static = static_slab_response(system, h, area, self.axis, self.flags)
        #: wall time (s) of the static solve
        self.static_wall = time.perf_counter() - t0
        self.mode_mass = static.mode_mass
        #: β of the static bond-network solve: a mass scaling that needs no elastic run
        self.static_beta = float(static.modulus)
        if not self.static_beta > 0:
            raise SceneError(f"the slab's static {scene['run']['mode']} modulus per unit law "
                             f"modulus is {self.static_beta:g}: it has no stiffness between "
                             "the plates (a packing whose bonds do not join them)")

    def measure(self, omega: float, modulus_scale: float, every_step: bool = False,
                mass_scaling: bool | None = None):
        """Run one frequency. modulus_scale: β|G*_law(ω)| in Pa (sets the mass scaling).
        every_step: sample the stress at every step instead of ``samples_per_period`` times a
        period (for undamped laws, whose free modes would alias onto ω). mass_scaling:
        overrides ``run.mass_scaling`` (the elastic β run is always quasi-static)."""
        from tibpm.engine import GroupMotion

        run = self.scene["run"]
        sim, system = self.sim, self.system
        real_density = not (run.get("mass_scaling", True) if mass_scaling is None
                            else mass_scaling)
        scale, omega1_target = mass_scale(run, omega, modulus_scale, self.h, self.density_eff,
                                          real_density)
        scaled = system.scale_density(scale)
        sim.set_masses(scaled.mass, scaled.inertia)
        bonds_dt = self.critical_of_scale(scale)
        dt_crit = min(bonds_dt, sim.term_stable_dt())
        period = 2 * math.pi / omega
        spp = run["samples_per_period"]
        steps_per_period = steps_in_period(self.scene, omega, dt_crit)
        if steps_per_period > run["max_steps_per_period"]:
            term_dt = sim.term_stable_dt()
            cause = (f"the [volumetric] term sets Δt (its stable step {term_dt:.3g} s, the "
                     f"bonds' {bonds_dt:.3g} s)" if term_dt < bonds_dt
                     else step_cause(self.law, dt_crit))
            raise SceneError(budget_message(self.scene, omega, steps_per_period, cause))
        dt = period / steps_per_period
        if every_step:
            spp = steps_per_period
        sim.set_dt(dt)
        amp = [0.0, 0.0, 0.0]
        amp[self.axis] = run["strain_amplitude"] * self.h
        sim.set_motion(PLATE_TOP, GroupMotion(amplitude=tuple(amp), omega=omega))
        sim.reset()
        n_samples = int(round(run["periods"] * spp))
        every = steps_per_period // spp
        times, stress, plate_force = [0.0], [0.0], [np.zeros((2, 3))]

        def sample(s):
            forces = s.group_forces()
            times.append(s.time)
            stress.append(-forces[PLATE_TOP, self.axis] / self.area)
            plate_force.append(forces[[PLATE_BOTTOM, PLATE_TOP]])

        if self.checkpoints is None:   # launched as the checkpointed run is
            from tibpm.scenes.checkpoints import aligned_check_every

            sim.run(n_samples * every, every, sample, aligned_check_every(every), dt_crit)
        else:
            self.checkpoints.run_batches(sim, n_samples * every, every, sample,
                                         {"times": times, "stress": stress,
                                          "plate_force": plate_force}, {"omega": omega},
                                         dt_estimate=dt_crit)
        times, stress = np.array(times), np.array(stress)
        strain = run["strain_amplitude"] * np.sin(omega * times)
        inertia = omega ** 2 * scale * self.mode_mass * self.h / self.area
        return {"time": times, "stress": stress, "strain": strain, "mass_scaling": scale,
                "plate_force": np.array(plate_force),
                "inertia_correction": inertia if run["inertia_correction"] and not real_density
                else 0.0,
                "time_step": dt, "critical_time_step": dt_crit,
                "steps": n_samples * every, "steps_per_period": steps_per_period,
                "omega1": omega1_target}


def fit_window(omega, run) -> tuple[float, float]:
    """(start, end) in s of the fitted whole periods."""
    period = 2 * math.pi / omega
    t0 = run["skip_periods"] * period
    whole = math.floor(run["periods"] - run["skip_periods"] + 1e-9)
    return t0, t0 + whole * period


def fit(result, omega, run, taus):
    from tibpm.analysis.oscillation import fit_moduli

    return fit_moduli(result["time"], result["stress"], omega, run["strain_amplitude"], taus,
                      window=fit_window(omega, run))
