"""A cantilever of N bonded spheres (moments on) against Euler–Bernoulli as N grows: the
discrete chain's closed form (tibpm.mechanics.chain_beam) and the static network solve.

    python benchmarks/cantilever_convergence.py [--markdown results/cantilever.md]
"""

from __future__ import annotations

import argparse
import subprocess
from pathlib import Path

import numpy as np
from tibpm.mechanics import chain_beam

ROOT = Path(__file__).resolve().parents[1]
R, K, ALPHA, FORCE = 0.5e-3, 1.0e6, 0.4, 1.0e-6
SIZES = (2, 3, 5, 10, 20, 40, 80)


def network_tip(system):
    """u_N (m) of the network solve, sphere 0's dofs held, F ŷ on sphere N."""
    return float(chain_beam.network_cantilever(system, K, ALPHA, FORCE)[0][-1])


def rows():
    out = []
    for n in SIZES:
        system = chain_beam.chain_system(n, R, 1000.0)
        length, rb = system.rest_length[0], system.bond_radius[0]
        u_chain, _ = chain_beam.tip(n, FORCE, length, rb, K, ALPHA)
        u_eb = chain_beam.euler_bernoulli_tip(n, FORCE, length, rb, K)
        u_net = network_tip(system)
        out.append((n, u_chain / u_eb - 1, (u_chain / u_eb - 1) * n ** 2,
                    u_net / u_chain - 1))
    return out, chain_beam.excess_constant(2 * R, 2 * R / np.sqrt(np.pi), ALPHA)


def markdown(table, const):
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                            capture_output=True, text=True).stdout.strip()
    lines = ["# A cantilever of bonded spheres against Euler–Bernoulli", "",
             "Regenerate:", "", "    python benchmarks/cantilever_convergence.py --markdown "
             "results/cantilever.md", "",
             f"Measured at commit {commit}. N + 1 touching spheres (r = 0.5 mm), area-matched "
             "bonds, bending and twisting moments on, α = 0.4, sphere 0 clamped, a force on "
             "sphere N. The discrete chain's tip deflection (closed form, "
             "`tibpm.mechanics.chain_beam`) exceeds Euler–Bernoulli F ℓ³/(3 k I) by "
             f"c/N², c = 3/(4πα) − 1/4 = {const:.6f}: its shear (κGA = α k A) and its "
             "discreteness. The static network solve (a direct sparse solve of the "
             "Jacobi-scaled stiffness) meets the closed form to round-off, which grows with "
             "the chain's condition number (~N⁴). The Taichi engine, settled under the load "
             "(tests/engine/test_cantilever.py, N = 6), meets it to 7.7e-13.", "",
             "| N | u_N / u_EB − 1 | × N² | network solve / closed form − 1 |",
             "|---|---|---|---|"]
    for n, excess, scaled, net in table:
        lines.append(f"| {n} | {excess:.4e} | {scaled:.6f} | {net:.1e} |")
    return "\n".join(lines) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--markdown", type=Path)
    args = ap.parse_args(argv)
    table, const = rows()
    text = markdown(table, const)
    print(text)
    if args.markdown:
        args.markdown.write_text(text)


if __name__ == "__main__":
    main()
