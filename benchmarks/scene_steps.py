#!/usr/bin/env python3
"""Per-step wall time of a packaged scene's default run: the step-kernel launches alone
(``us_per_step_launch``) and the whole stepping loop with its host work (checks, samples,
callbacks: ``us_per_step_run``), each Simulation's first launch and first probe (compile or
cache load) left out; the run is stopped once the launches have taken SECONDS (checked at the
end of each ``Simulation.run``). Prints one JSON line. Compare with
``benchmarks/bench_bonds.py --sizes B --no-lammps`` at the scene's bond count B.

Usage::

    python benchmarks/scene_steps.py SCENE [SECONDS]
"""
import sys, time, json, importlib, tempfile
scene = sys.argv[1]; budget = float(sys.argv[2]) if len(sys.argv) > 2 else 4.0
sm = importlib.import_module("tibpm.engine.simulation")
acc = {"launch_s": 0.0, "run_s": 0.0, "steps": 0, "bonds": 0, "particles": 0, "terms": "", "path": ""}
orig_launch, orig_run = sm.Simulation._launch, sm.Simulation.run
first = set()
class Enough(KeyboardInterrupt):
    pass
def launch(self, n):
    t = time.perf_counter(); r = orig_launch(self, n); d = time.perf_counter() - t
    if id(self) not in first:        # first launch compiles / loads the cache
        first.add(id(self)); acc["first_s"] = acc.get("first_s", 0.0) + d; return r
    acc["launch_s"] += d; acc["steps"] += n
    acc["bonds"] = self.system.n_bonds; acc["particles"] = self.system.n_particles
    acc["terms"] = ",".join(type(t).__name__ for t in self.terms)
    acc["path"] = "serial" if self.serial else self.accumulate
    acc["law"] = self.law.name; acc["moments"] = self.moments
    return r
def run(self, *a, **k):
    t = time.perf_counter()
    try:
        return orig_run(self, *a, **k)
    finally:
        acc["run_s"] += time.perf_counter() - t
        if acc["launch_s"] > budget:
            raise Enough()
sm.Simulation._launch, sm.Simulation.run = launch, run
dg = importlib.import_module("tibpm.engine.diagnostics")
orig_probe = dg.Diagnostics.probe
probed = set()
def probe(self):
    t = time.perf_counter(); r = orig_probe(self); d = time.perf_counter() - t
    if id(self) not in probed:
        probed.add(id(self)); acc["first_s"] = acc.get("first_s", 0.0) + d
    else:
        acc["probe_s"] = acc.get("probe_s", 0.0) + d; acc["probes"] = acc.get("probes", 0) + 1
    return r
dg.Diagnostics.probe = probe
cli = importlib.import_module("tibpm.cli.main")
with tempfile.TemporaryDirectory() as out:
    try:
        cli.main(["scene", "run", scene, "--quiet", "--out", out])
    except BaseException as e:
        pass
acc["scene"] = scene
acc["us_per_step_launch"] = 1e6 * acc["launch_s"] / max(1, acc["steps"])
acc["us_per_step_run"] = 1e6 * (acc["run_s"] - acc.get("first_s", 0.0)) / max(1, acc["steps"])
print(json.dumps(acc))
