"""The minimum image on a periodic axis: the one formula, for numpy arrays (the neighbour
search, before Taichi starts) and for Taichi values (the bond kinematics)."""


def wrap(component, length, rnd):
    """A coordinate difference (m) moved to its nearest periodic image along an axis of
    ``length`` (m); ``rnd`` rounds to the nearest integer (``numpy.round`` or ``ti.round``)."""
    return component - length * rnd(component / length)
