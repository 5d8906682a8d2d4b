"""The minimum image on a periodic axis: the one formula, for numpy arrays (the neighbour
search, before Taichi starts) and for Taichi values (the bond kinematics)."""


def wrap(component, length, rnd):
    """A coordinate difference (m) moved to its nearest periodic image along an axis of
    ``length`` (m); ``rnd`` rounds to the nearest integer (``numpy.round`` or ``ti.round``)."""
    return component - length * rnd(component / length)


def bond_vectors(system, position=None):
    """(B, 3) m: x_j − x_i of ``system``'s bonds (numpy) at ``position`` (N, 3) m (default:
    the rest positions), each at the nearest periodic image on the system's periodic axes."""
    import numpy as np

    x = system.position if position is None else position
    d = x[system.bond_j] - x[system.bond_i]
    size = system.box_size
    for a in range(3):
        if system.periodic[a]:
            d[:, a] = wrap(d[:, a], size[a], np.round)
    return d
