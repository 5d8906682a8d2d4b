"""Code choices of the step kernels, as one frozen object handed to the builder.

Each field is a measured choice (``benchmarks/bench_bonds.py``, ``results/performance.md``);
none changes a result beyond rounding. Make a variant with :func:`dataclasses.replace`:
``Simulation(..., tuning=replace(Tuning(), domain_chunk=64))``.
"""

from __future__ import annotations

from dataclasses import dataclass

from tibpm.laws.params import plain


@dataclass(frozen=True)
class Tuning:
    """batch: bonds per iteration of the bond loop (unrolled straight-line code the compiler
    interleaves). simd: bonds side by side on the CPU (W-vector arithmetic, every input loaded
    first and every store last) when the history has at most ``simd_max_history`` slots (longer
    histories overflow the registers); 0 or 1 switches it off. bond_blocks: with SIMD bonds,
    the bond indices, geometry and buffers stored in 8-bond blocks, component-major (one vector
    load per component of a batch). spin_threads: below ``spin_below`` bonds on a CPU, in the
    gather mode, all steps of a call in one launch, one task per thread with spin barriers
    between phases (work handed out in chunks of ``p_chunk`` particles and ``b_chunk`` batches)
    instead of the thread pool's start and wait for every loop of every step; both are timed and
    the faster one taken, the other re-timed every ``spin_explore`` calls. domain_chunk: bonds
    per chunk of the domains step (:mod:`tibpm.engine.step_paths.domain_plan`); domain_count:
    its number of domains (None: chosen by the plan); domain_max_halo: a sample whose domain
    plan leaves more than this
    fraction of its particles in the halo takes the gather step by default.
    """

    batch: int = 8
    simd: int = 8
    simd_max_history: int = 16
    bond_blocks: bool = True
    spin_threads: bool = True
    spin_below: int = 50_000
    spin_explore: int = 32
    p_chunk: int = 512
    b_chunk: int = 64
    domain_chunk: int = 512
    domain_count: int | None = None
    domain_max_halo: float = 0.3

    def __post_init__(self):
        for name in ("batch", "p_chunk", "b_chunk", "domain_chunk", "spin_explore"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"Tuning.{name} = {plain(getattr(self, name))!r}: must be >= 1")
        if self.simd not in (0, 1, 2, 4, 8):
            raise ValueError(f"Tuning.simd = {plain(self.simd)!r}: expected 0, 1, 2, 4 or 8")
