"""The words for what a simulation compiles: one list, used by
:meth:`Simulation.describe_terms` and by ``tibpm scene describe`` (which builds the same law and
term objects as the run, without Taichi)."""


def compiled_terms(law, alpha: float, tangential: bool, moments: bool, prescribed_groups=(),
                   terms=(), periodic=(False, False, False), space=None,
                   bonds: bool = True) -> list[str]:
    """One line per force term compiled into the step kernels, then one naming what is not;
    ``space``: a deforming cell's line comes before the terms'; ``bonds`` False: a sample
    without bonds (its bond loop runs over none; the law's words are left out)."""
    out = []
    if bonds:
        out.append(f"bond normal force ({law.describe()})")
    tangential, moments = tangential and bonds, moments and bonds
    if tangential:
        out.append(f"bond tangential force (same law, every k and μ × α = {alpha})")
    if moments:
        out.append(f"bond bending moment (I = πR_b⁴/4) and twisting moment (J = 2I, × α = {alpha})")
    if len(prescribed_groups):
        out.append("prescribed motion of groups " + ", ".join(map(str, sorted(prescribed_groups))))
    if space is not None and space.describe() is not None:
        out.append(space.describe())
    out += [t.describe() for t in terms]
    axes = "".join("xyz"[a] for a in range(3) if periodic[a])
    if axes:
        out.append(f"periodic minimum image along {axes}")
    names = {t.name for t in terms}
    missing = [what for what, on in (("bonds", bonds), ("gravity", "gravity" in names),
                                     ("wall and particle contacts",
                                      bool(names & {"contacts", "walls"})),
                                     ("tangential force", tangential),
                                     ("bending/twisting moments", moments),
                                     ("periodic images", bool(axes))) if not on]
    if missing:
        out.append("not compiled: " + ", ".join(missing))
    return out
