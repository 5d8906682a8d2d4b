"""Scene ``free_vibration``: a bonded sample released from a uniform stretch along x, no plates.

The smallest scene (two particles and one bond by default). Records the kinetic energy and the
mean bond strain against time; with two particles the oscillation period is
2π/√(y(1/m_i + 1/m_j)), y = kA/L.
"""

from __future__ import annotations

import time

import numpy as np

from tibpm.scenes.schema import Scene, Spec
from tibpm.scenes import build as common
from tibpm.scenes.runner import SceneRunner

NAME = "free_vibration"
RUN_SCHEMA = {
    "stretch": Spec("float", "initial uniform strain along x", gt=-0.5, lt=0.5),
    "duration": Spec("float", "simulated time", "s", gt=0),
    "samples": Spec("int", "number of recorded samples", ge=2),
}
DEFAULTS = common.packaged_defaults(NAME)


def check(scene: Scene):
    common.check_packing(scene)
    common.check_time(scene)
    common.refuse_volumetric(scene, "free_vibration takes no volumetric term (yet)")
    if scene["packing"].get("kind") == "random":
        # a free body: floppy modes only warned, and only where a packing made them (a lattice
        # pair or block is the free body the scene was asked for)
        common.check_scene_networks(scene, refuse=False)


def describe_terms(scene: Scene) -> list[str]:
    return common.describe_terms(scene)


def build(scene: Scene):
    """(system, law, dt, dt_critical): the sample, its law and the time step."""
    from tibpm.mechanics.stable_dt import critical_time_step

    x, r, box = common.make_packing(scene)
    system = common.make_system(scene, x, r, box)
    law = common.scene_bond_law(scene)
    flags = common.bond_flags(scene)
    dt_crit = critical_time_step(system, law, **flags)
    return system, law, scene["time"]["safety_factor"] * dt_crit, dt_crit


def run(scene: Scene, out_dir, progress: bool = True, checkpoints=None):
    """Run the scene; write ``OUT/NAME.nc`` (NAME: the scene's name); return its path. When the
    run stops early (instability, Ctrl-C) the record up to then is written, marked partial,
    and the exception is raised with its ``record_path``. checkpoints: a
    :class:`~tibpm.scenes.checkpoints.SceneCheckpoints` (checkpoints in the run, with the
    series so far; its ``resumed`` state is where the run goes on from)."""
    from tibpm.engine import Simulation
    from tibpm.io.record import KeptRecord, RecordBuilder, record_path
    from tibpm.scenes.checkpoints import phase_runner

    t0 = time.perf_counter()
    system, law, dt, dt_crit = build(scene)
    terms = common.TermRecords(common.scene_terms(scene))
    sim = Simulation(system, law, dt, terms=terms.terms, **common.bond_flags(scene))
    stretch = scene["run"]["stretch"]
    x0 = system.position
    stretched = x0.copy()
    stretched[:, 0] = x0[:, 0].min() + (x0[:, 0] - x0[:, 0].min()) * (1.0 + stretch)
    sim.x.from_numpy(stretched)
    n_steps = max(1, int(round(scene["run"]["duration"] / dt)))
    every = max(1, n_steps // scene["run"]["samples"])
    times, energy, strain = [], [], []
    i, j, L0 = system.bond_i, system.bond_j, system.rest_length

    def sample(s):
        terms.sample(s)   # first: a run stopped in between keeps no shorter series
        pos = s.x.to_numpy()
        times.append(s.time)
        energy.append(s.diagnostics()["kinetic_energy"])
        strain.append(float(np.mean(np.linalg.norm(pos[j] - pos[i], axis=1) / L0 - 1.0)))

    def dataset(status):
        reporter.advance(sim.step_count, f"{sim.step_count} of {n_steps} steps")
        record = RecordBuilder(scene, law)
        record.add("kinetic_energy", "time", energy, "J", "kinetic energy of the particles")
        record.add("mean_bond_strain", "time", strain, "1", "mean bond strain (L − L0)/L0")
        terms.add_to(record, len(times))
        record.add_coord("time", times, "s", "time")
        return record.dataset(status, time.perf_counter() - t0, time_step_s=dt,
                              critical_time_step_s=dt_crit, steps=sim.step_count,
                              particles=system.n_particles, bonds=system.n_bonds)

    sample(sim)
    reporter = common.Progress(n_steps, progress)
    series = {"time": times, "energy": energy, "strain": strain,
              **{f"term.{name}": entry[1] for name, entry in terms.series.items()}}
    with KeptRecord(record_path(out_dir, scene), dataset, common.explainer(scene)) as kept:
        phase_runner(checkpoints, series)("vibration", sim, n_steps, every, sample, dt_crit)
    if checkpoints is not None:
        checkpoints.finished()
    return kept.path


# ----------------------------------------------------------------------------- runner

RUNNER = SceneRunner(NAME, RUN_SCHEMA, DEFAULTS, check, describe_terms, run,
                     run_keywords={"checkpoints"})
