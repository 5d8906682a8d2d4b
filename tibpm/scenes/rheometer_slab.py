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
from tibpm.scenes import build as common
from tibpm.scenes.build import PLATE_BOTTOM, PLATE_TOP, build_slab  # noqa: F401 (the slab's)


def static_slab_response(system, h, area, axis, flags):
    """The slab's static response to a unit plate displacement (the linear bond-network solve
    of tibpm.mechanics.network_solver, plate rotations held): its ``modulus`` is the static β
    (σ_top/(U/H) per unit law modulus, no run needed), its ``mode_mass`` Σ m u² + I θ² (kg;
    u in m/m, θ in rad/m) the sample inertia that lowers G′ by ω² S × this × H/A to second
    order in ω."""
    from tibpm.mechanics.network_solver import slab_response

    return slab_response(system, PLATE_BOTTOM, PLATE_TOP, axis, h, area, **flags)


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


class Rheometer:
    """One slab and its law on Taichi; :meth:`measure` runs one frequency."""

    def __init__(self, scene: Scene, system, h, area, law, volumetric: bool = True):
        """volumetric: build the scene's [volumetric] term (False: the bonds alone, as the
        elastic β run measures them)."""
        from tibpm.engine import GroupMotion, Simulation
        from tibpm.mechanics.stable_dt import critical_time_step

        self.scene, self.system, self.h, self.area, self.law = scene, system, h, area, law
        self.flags = common.bond_flags(scene)
        self.axis = slab_axis(scene)
        self.critical = lambda sys_: critical_time_step(
            sys_, law, prescribed_groups=(PLATE_BOTTOM, PLATE_TOP), **self.flags)
        dt0 = scene["time"]["safety_factor"] * self.critical(system)
        term, self.volumetric_info = (common.volumetric_term(scene, system, 0.0, self.flags)
                                      if volumetric else (None, {}))
        self.sim = Simulation(system, law, dt0, motions={PLATE_BOTTOM: GroupMotion(),
                                                          PLATE_TOP: GroupMotion()},
                              terms=[term] if term is not None else [], **self.flags)
        self.density_eff = effective_density(system, h, area)
        static = static_slab_response(system, h, area, self.axis, self.flags)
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
        dt_crit = min(self.critical(scaled), sim.term_stable_dt())
        period = 2 * math.pi / omega
        spp = run["samples_per_period"]
        steps_per_period = steps_in_period(self.scene, omega, dt_crit)
        if steps_per_period > run["max_steps_per_period"]:
            raise SceneError(
                f"run.max_steps_per_period = {run['max_steps_per_period']}: ω = {omega} rad/s "
                f"needs {steps_per_period} steps per period at the quasi-static mass scaling")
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

        sim.run(n_samples * every, every, sample, dt_estimate=dt_crit)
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
