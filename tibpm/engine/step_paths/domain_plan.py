"""The plan of the "domains" step on a CPU: bond forces added straight into the particles, each
particle advanced as soon as its last bond is done, while its data are still in the cache.

The bonds (in storage order) are cut into chunks of ``chunk`` bonds and the chunks into
``n_domains`` domains of consecutive chunks. A thread sweeps a whole domain: a chunk of bonds,
then the particles that chunk completes, then the next chunk. The force of a bond goes straight
into its particles' force sums, with no per-bond buffer, when the particle belongs to the
domain: a particle belongs to the domain of its last bond (the largest bond index touching it).
A particle with a bond in an earlier domain is a *halo* particle: that earlier bond's share
goes to a crossing slot, and the particle is advanced after every domain is done (a barrier),
from its sums plus its slots. So no two threads ever add to one particle, no particle moves
while another thread's bond still reads it, and the sums are taken in one fixed order (the
result does not depend on which thread runs which domain).

Correct for any bond order; fast when bonds are sorted by their lower particle index and the
particles are numbered along the sample (a lattice or a sorted packing): then few particles are
halo and a particle's bonds are a few chunks apart. Built once, in numpy, by :func:`plan_domains`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class DomainPlan:
    """Index arrays of the domains step (int32 unless said).

    domain_chunks (D + 1,): domain d is the chunks domain_chunks[d] .. domain_chunks[d+1]-1.
    done_start (K + 1,), done (M,): the particles (not halo) advanced after chunk k are
    done[done_start[k]:done_start[k+1]], in increasing order.
    halo (H,): the halo particles, increasing; halo_start (H + 1,): their crossing slots are
    halo_start[e] .. halo_start[e+1]-1.
    cross_code (B,): -1 for a bond with both ends in its domain, else a row of cross_slots.
    cross_slots (C, 2): the crossing slot of the bond's i end and j end (-1: that end is direct).
    """

    chunk: int
    n_chunks: int
    domain_chunks: np.ndarray
    done_start: np.ndarray
    done: np.ndarray
    halo: np.ndarray
    halo_start: np.ndarray
    cross_code: np.ndarray
    cross_slots: np.ndarray

    @property
    def n_domains(self) -> int:
        return len(self.domain_chunks) - 1

    @property
    def n_slots(self) -> int:
        return int(self.halo_start[-1])

    def halo_fraction(self, n_particles: int) -> float:
        return len(self.halo) / max(1, n_particles)


def plan_domains(bond_i: np.ndarray, bond_j: np.ndarray, n_particles: int, n_domains: int,
               chunk: int = 512) -> DomainPlan:
    """The domain plan of B bonds (bond_i, bond_j: (B,) particle indices) over n_particles
    particles, with n_domains domains of whole chunks of ``chunk`` bonds (a multiple of 8)."""
    if chunk <= 0 or chunk % 8:
        raise ValueError(f"chunk = {chunk}: expected a positive multiple of 8 bonds")
    bond_i = np.asarray(bond_i, np.int64)
    bond_j = np.asarray(bond_j, np.int64)
    nb = len(bond_i)
    n_chunks = max(1, -(-nb // chunk))
    n_domains = int(max(1, min(n_domains, n_chunks)))
    domain_chunks = np.round(np.linspace(0, n_chunks, n_domains + 1)).astype(np.int64)
    bond_ids = np.arange(nb)
    ends = np.concatenate([bond_i, bond_j])
    both = np.concatenate([bond_ids, bond_ids])
    last = np.full(n_particles, -1, np.int64)
    first = np.full(n_particles, nb, np.int64)
    np.maximum.at(last, ends, both)
    np.minimum.at(first, ends, both)
    chunk_domain = np.searchsorted(domain_chunks, np.arange(n_chunks), side="right") - 1
    bonded = last >= 0
    owner = np.zeros(n_particles, np.int64)
    owner[bonded] = chunk_domain[last[bonded] // chunk]
    first_domain = np.zeros(n_particles, np.int64)
    first_domain[bonded] = chunk_domain[first[bonded] // chunk]
    is_halo = bonded & (first_domain != owner)
    # particles advanced after a chunk: those whose last bond is in it (bondless ones: chunk 0)
    done_chunk = np.where(bonded, last // chunk, 0)
    done = np.flatnonzero(~is_halo)
    done = done[np.argsort(done_chunk[done], kind="stable")]
    done_start = np.zeros(n_chunks + 1, np.int64)
    np.cumsum(np.bincount(done_chunk[done], minlength=n_chunks), out=done_start[1:])
    # crossing ends: a bond's end whose particle belongs to a later domain than the bond
    bond_domain = chunk_domain[bond_ids // chunk] if nb else np.zeros(0, np.int64)
    cross_end = owner[ends] != np.concatenate([bond_domain, bond_domain])
    halo = np.flatnonzero(is_halo)
    slot_end = np.flatnonzero(cross_end)  # into ends / both
    order = np.lexsort((both[slot_end], ends[slot_end]))  # by particle, then bond
    slot_end = slot_end[order]
    slot_of_end = np.full(2 * nb, -1, np.int64)
    slot_of_end[slot_end] = np.arange(len(slot_end))
    halo_start = np.zeros(len(halo) + 1, np.int64)
    np.cumsum(np.bincount(np.searchsorted(halo, ends[slot_end]), minlength=len(halo)),
              out=halo_start[1:])
    crossing = np.flatnonzero(cross_end[:nb] | cross_end[nb:])
    cross_code = np.full(nb, -1, np.int64)
    cross_code[crossing] = np.arange(len(crossing))
    cross_slots = np.stack([slot_of_end[crossing], slot_of_end[nb + crossing]], 1)
    i32 = lambda a: np.ascontiguousarray(a, np.int32)  # noqa: E731
    return DomainPlan(chunk=chunk, n_chunks=n_chunks, domain_chunks=i32(domain_chunks),
                     done_start=i32(done_start), done=i32(done), halo=i32(halo),
                     halo_start=i32(halo_start), cross_code=i32(cross_code),
                     cross_slots=i32(cross_slots.reshape(-1, 2)))


def choose_plan(bond_i, bond_j, n_particles: int, threads: int, chunk: int = 512,
                max_halo: float = 0.1) -> DomainPlan:
    """The plan with the most domains (8, 4, 2 or 1 per thread: dynamic load balance) whose
    halo holds at most ``max_halo`` of the particles, and at least 4 chunks per domain."""
    nb = len(bond_i)
    n_chunks = max(1, -(-nb // chunk))
    plan = None
    for per_thread in (8, 4, 2, 1):
        d = min(per_thread * threads, max(1, n_chunks // 4))
        plan = plan_domains(bond_i, bond_j, n_particles, d, chunk)
        if plan.halo_fraction(n_particles) <= max_halo:
            return plan
    return plan
