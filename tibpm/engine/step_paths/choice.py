"""Which step path and accumulation a simulation takes (the measured winners:
``benchmarks/bench_bonds.py``, ``results/performance.md``).

- accumulation: "domains" on a CPU (forces straight into the particles, :mod:`tibpm.engine.step_paths.domain_plan`),
  "atomic" on a GPU and whenever a term needs a pair loop, "gather" on request or when the
  domain plan would leave more than ``Tuning.domain_max_halo`` of the particles in the halo;
- serial (one thread, all steps in one launch) below ``serial_below`` bonds on a CPU;
- in the gather mode, spin-barrier threads or the thread pool per call, whichever has the
  smaller measured wall time per step (:class:`PathTimer`).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class PathChoice:
    mode: str
    serial: bool
    hist_order: str
    simd: int
    domain_plan: object = None


def choose_paths(system, history_size: int, on_cpu: bool, threads: int, tuning, *,
                 accumulate=None, hist_layout="auto", serial_below=4000,
                 pair_loop=False, step_begin=False) -> PathChoice:
    """pair_loop: a term adds pair forces; step_begin: the space runs at each step's beginning
    (a deforming cell); either takes atomic adds."""
    chosen = accumulate is None
    if accumulate is None:
        accumulate = "atomic" if (pair_loop or step_begin or not on_cpu) else "domains"
    if accumulate not in ("domains", "gather", "atomic"):
        raise ValueError(f"accumulate = {accumulate!r}: expected 'domains', 'gather' or 'atomic'")
    if accumulate == "domains" and not on_cpu:
        raise ValueError("accumulate = 'domains' runs on a CPU arch only; use 'atomic'")
    if pair_loop and accumulate != "atomic":
        raise ValueError(f"accumulate = {accumulate!r}: a term with a pair loop needs "
                         "'atomic' (pair forces are added atomically)")
    if step_begin and accumulate != "atomic":
        raise ValueError(f"accumulate = {accumulate!r}: a deforming cell needs 'atomic' (its "
                         "step beginning runs in the serial and thread-pool paths)")
    serial = system.n_bonds < serial_below and on_cpu
    plan = None
    if accumulate == "domains":
        from tibpm.engine.step_paths.domain_plan import choose_plan, plan_domains

        if tuning.domain_count:
            plan = plan_domains(system.bond_i, system.bond_j, system.n_particles,
                              tuning.domain_count, chunk=tuning.domain_chunk)
        else:
            plan = choose_plan(system.bond_i, system.bond_j, system.n_particles, threads,
                               chunk=tuning.domain_chunk)
        if (chosen and not serial
                and plan.halo_fraction(system.n_particles) > tuning.domain_max_halo):
            accumulate, plan = "gather", None  # particles numbered far from their bonds
    simd = (int(tuning.simd) if on_cpu and accumulate != "atomic"
            and history_size <= tuning.simd_max_history else 0)
    simd = simd if simd > 1 else 1
    if hist_layout == "auto":
        hist_layout = ("block" if simd > 1 else "bond") if on_cpu else "channel"
    if hist_layout not in ("bond", "channel", "block"):
        raise ValueError(f"hist_layout = {hist_layout!r}: expected 'auto', 'bond', 'channel' "
                         "or 'block'")
    return PathChoice(accumulate, serial, hist_layout, simd, plan)


@dataclass
class PathTimer:
    """Spin threads or the thread pool for the next call: the one with the smaller wall time
    per step so far; the other is timed again every ``explore`` calls."""

    explore: int = 32
    calls: int = 0
    cost: dict = field(default_factory=lambda: {"spin": None, "pool": None})  # s per step
    runs: dict = field(default_factory=lambda: {"spin": 0, "pool": 0})  # first call compiles

    def choose(self) -> str:
        self.calls += 1
        spin, pool = self.cost["spin"], self.cost["pool"]
        if spin is None:
            return "spin"
        if pool is None:
            return "pool"  # (twice: the first call compiles)
        best = "spin" if spin <= pool else "pool"
        if self.calls % self.explore == 0:
            return "pool" if best == "spin" else "spin"
        return best

    def record(self, path: str, seconds_per_step: float):
        self.runs[path] += 1
        if self.runs[path] > 1:
            old = self.cost[path]
            self.cost[path] = (seconds_per_step if old is None
                               else 0.7 * old + 0.3 * seconds_per_step)
