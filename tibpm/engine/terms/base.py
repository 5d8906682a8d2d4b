"""The force-term interface: how a piece of physics joins the step.

A term is given to the :class:`~tibpm.engine.simulation.Simulation` (``terms=[...]``) and
compiled into its step path (nothing of a term not given is compiled). It declares:

- ``name`` and :meth:`describe` (what ``tibpm scene describe`` lists);
- :meth:`allocate`: its Taichi fields, once, before the kernels are built;
- :meth:`particle_force`: a Taichi function ``(p) -> (force (3,) N, torque (3,) N·m)`` added
  whenever particle p is kicked (never stored in the force sums); or None;
- ``pair_loop`` and :meth:`pair_force`: ``(k, dt)`` adding pair k's force atomically into
  ``state.f``/``state.torque``, k in range(:meth:`pair_count`) (then atomic adds are taken);
- :meth:`step_begin`: ``(t_new, dt)`` once per step before the force loops (walls); or None;
- :meth:`before_launch`: a host hook before a launch of ``n`` steps; returns how many it may run;
- :meth:`force_filter`: ``(p, force, torque) -> (force, torque)`` on a free particle's total
  before each half-kick (local damping); or None;
- ``edits_bonds`` and :meth:`bond_filter`: ``(b, i, j, force_i, torque_i, torque_j) -> (the
  same)`` applied to every bond's result before delivery (breakage; allocated first);
- :meth:`reset`; :meth:`stable_dt`: its limit on Δt (s), or None;
- :meth:`record`: what it records at a sample, ``{name: (array, units, long_name)}``.
"""



def no_pair_force():
    """A pair force ``(k, dt)`` that adds nothing: that of a pair-loop term with no pairs of
    its own (``pair_count`` 0), which takes the loop for its step hooks."""
    import taichi as ti

    @ti.func
    def nothing(k, dt):
        pass

    return nothing


class ForceTerm:
    name = "?"
    pair_loop = False
    needs_rotation = False
    edits_bonds = False

    def allocate(self, sim) -> None:
        """Allocate the term's fields (``sim`` the Simulation being built)."""

    def particle_force(self, sim):
        """A ti.func (p) -> (force, torque), or None."""
        return None

    def pair_count(self) -> int:
        return 0

    def pair_force(self, sim):
        """A ti.func (k, dt) adding pair k's force atomically, or None."""
        return None

    def step_begin(self, sim):
        """A ti.func (t_new, dt) run once per step before the force loops, or None."""
        return None

    def before_launch(self, sim, n: int) -> int:
        """Host hook before a launch of n steps: how many of them it may run (1..n)."""
        return n

    def force_filter(self, sim):
        """A ti.func (p, force, torque) -> (force, torque), or None."""
        return None

    def bond_filter(self, sim, geometry):
        """A ti.func (b, i, j, force_i, torque_i, torque_j) -> the three, or None; geometry(b)
        the bond's (L, R_b, r_i/(r_i + r_j), A/L)."""
        return None

    def reset(self, sim) -> None:
        """Back to the start (the simulation's reset)."""

    def stable_dt(self, sim) -> float | None:
        """The term's limit on Δt (s), None when it sets none."""
        return None

    def record(self, sim) -> dict:
        return {}

    def describe(self) -> str:
        return self.name


def particle_sums(acc, n: int, count: int, add):
    """A :meth:`ForceTerm.step_begin` function ``(t_new, dt)``: ``acc[p] = 0`` for the ``n``
    particles, then ``add(k)`` (a ti.func adding item k's share into ``acc``) for k < ``count``."""
    import taichi as ti

    @ti.func
    def sums(t_new, dt):
        for p in range(n):
            acc[p] = 0.0
        for k in range(count):
            add(k)

    return sums


class LinearStiffnessTerm(ForceTerm):
    """A term with a linearised force of its own, ``linear_restoring(system)``: u (N, 3) m ->
    f (N, 3) N; its stable Δt is that of the bonds and the term together."""

    def linear_restoring(self, system):
        raise NotImplementedError

    def stable_dt(self, sim) -> float:
        """The stable Δt (s) of the bonds and this term together (one power iteration on both
        stiffnesses), before any safety factor; mass-scaled masses count."""
        return stable_dt_with(sim, self, self.linear_restoring)


def stable_dt_with(sim, term, restoring_of) -> float:
    """The stable Δt (s) of the bonds and a term with a linear stiffness together, before any
    safety factor: one power iteration over both (:func:`tibpm.mechanics.stable_dt.critical_time_step`
    with ``extra = restoring_of(system)``, the system with ``sim``'s present, maybe scaled,
    masses), cached on ``term`` while the masses and the law stay."""
    import dataclasses

    import numpy as np

    from tibpm.mechanics.stable_dt import critical_time_step

    key = (float(np.sum(sim.mass)), float(np.sum(sim.inertia)), id(sim.law))
    cached = getattr(term, "_stable_dt_cache", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    system = dataclasses.replace(sim.system, mass=np.asarray(sim.mass, float),
                                 inertia=np.asarray(sim.inertia, float))
    prescribed = tuple(sim.prescribed.motions) if sim.prescribed is not None else ()
    dt = critical_time_step(system, sim.law, alpha=sim.alpha, tangential=sim.tangential,
                            moments=sim.moments, prescribed_groups=prescribed,
                            extra=restoring_of(system))
    term._stable_dt_cache = (key, dt)
    return dt
