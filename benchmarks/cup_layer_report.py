"""The frictionless cup's boundary layers, measured by the static solve between rigid walls
(``walled_response``), and the cup's random-packing deviation they predict, against the
extrusion scene's plate stress over seeds.

The packing kind of ``scenes/extrusion_random.toml`` (``random_packing``, φ = 0.55, one radius,
d = 0.75 mm, λ = 1.2, area-matched bonds, α = 1), generated in each geometry's own box with
walls on its non-periodic faces, as the cup's sample is:

- bulk: fully periodic, the cup scene's box (8 × 8 × 10 d): M = C11 (mean of the diagonal);
- ends: slabs periodic in x and y (8 × 8 d), between a bottom and a plate (z walls);
- sides: columns periodic in y and z (8 × 10 d), between two side walls (x), strained along z;
- cups: closed boxes W × W × H_box, all six faces walls (the scene's cup: 8 × 8 × 10 d).

Each gives σ/ε per unit law modulus; ℓ per seed from β/M − 1 = ℓ_e/H (ends, H = the centres'
extent), 2ℓ_s/W (sides, W wall to wall), or the cups' least squares ℓ_e/H + ℓ_s P/A over the
fitting sizes (not the scene's). The scene's dynamic runs (compression at 0.012 m/s to 1.8 %
strain, t = 0.01 s; walls 1e8 Pa, the default, and 1e10 Pa) give the measured deviation
σ/σ_bulk − 1 against the record's own bulk prediction.

    python benchmarks/cup_layer_report.py [--seeds 4] [--records DIR] [--replot]

writes results/cup_layer.md (and results/cup_layer.json: every seed's numbers); --records: where
the scene's runs are kept (run there when missing); --replot: the page from the json.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tibpm.analysis.ensembles import interval_text, mean_interval
from tibpm.mechanics.linear_prediction import layer_corrected_factor
from tibpm.mechanics.network_solver import bulk_factors, walled_response
from tibpm.sample.packing import random_packing
from tibpm.sample.system import build_system

D = 0.75e-3                    # m: the scene's particle diameter
PHI, LAMBDA = 0.55, 1.2
SCENE_BOX = (8, 8, 10)         # d: the scene's cup (6 × 6 × 7.5 mm)
END_HEIGHTS = (4, 6, 8, 12)    # box heights of the slabs, d
SIDE_WIDTHS = (4, 6, 8, 12)    # widths of the columns, d
CUP_FIT = ((6, 6), (6, 14), (12, 6), (12, 14))   # (W, H_box) d of the cups fitted
WALLS = (1e8, 1e10)            # Pa: the scene's default wall modulus and a stiff one
ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "results" / "cup_layer.json"
RUN = ["--set", "run.compress_time=0.01", "--set", "run.hold_time=0.0", "--set",
       "run.vtk=false", "--set", "run.samples=20"]


def packing(box, seed, periodic):
    x, r, bx = random_packing([b * D for b in box], PHI, D / 2, 0.0, seed, periodic)
    return build_system(x, r, 1000.0, LAMBDA, bx, periodic), x, r


def walled(box, seed, periodic) -> dict:
    """σ/ε of the packing between walls on its non-periodic faces, its H and W (m)."""
    t0 = time.perf_counter()
    system, x, r = packing(box, seed, periodic)
    lo, hi = (x - r[:, None]).min(0), (x + r[:, None]).max(0)
    res = walled_response(system, [a for a in range(3) if not periodic[a]], lo, hi, 2)
    return {"beta": res.modulus, "h": float(np.ptp(x[:, 2])), "w": float(hi[0] - lo[0]),
            "released": res.released, "contacts": len(res.contact_particle),
            "particles": system.n_particles, "wall": time.perf_counter() - t0}


def bulk(seed, box=SCENE_BOX) -> float:
    return bulk_factors(packing(box, seed, (True,) * 3)[0]).uniaxial_strain_factor


#: the chain test's cup (tests/scenes/test_random_cup_chain.py), d
CHAIN_BOX = (5, 5, 6)


def chain_cups(seeds) -> list:
    """The chain test's small cup per seed: its static σ/ε and its periodic twin's M."""
    return [{"beta": walled(CHAIN_BOX, s, (False,) * 3)["beta"], "m": bulk(s, CHAIN_BOX)}
            for s in seeds]


def scene_run(seed, modulus, records) -> dict:
    """The scene's plate stress over its bulk prediction at the end of the run (1.8 %)."""
    import xarray as xr

    out = Path(records) / f"E{modulus:g}_seed{seed}"
    path = out / "extrusion_random.nc"
    if not path.exists():
        subprocess.run(["tibpm", "scene", "run", "extrusion_random", *RUN, "--set",
                        f"run.wall_modulus={modulus:g}", "--set", f"packing.seed={seed}",
                        "--out", str(out), "--quiet"], check=True)
    with xr.open_dataset(path) as ds:
        return {"deviation": float(ds.stress[-1] / ds.stress_predicted[-1] - 1),
                "strain": float(ds.strain[-1]), "factor": float(ds.attrs["uniaxial_strain_factor"])
                if "uniaxial_strain_factor" in ds.attrs else None,
                "wall": float(ds.attrs["wall_time_s"])}


def measure(seeds, records) -> dict:
    data = {"bulk": [bulk(s) for s in seeds]}
    print("bulk", mean_interval(data["bulk"]), flush=True)
    data["ends"] = {str(h): [walled((8, 8, h), s, (True, True, False)) for s in seeds]
                    for h in END_HEIGHTS}
    print("ends done", flush=True)
    data["sides"] = {str(w): [walled((w, 8, 10), s, (False, True, True)) for s in seeds]
                     for w in SIDE_WIDTHS}
    print("sides done", flush=True)
    data["cups"] = {f"{w}x{h}": [walled((w, w, h), s, (False,) * 3) for s in seeds]
                    for w, h in CUP_FIT + (SCENE_BOX[1:],)}
    print("cups done", flush=True)
    return data


def runs(seeds, records) -> dict:
    return {f"{e:g}": [scene_run(s, e, records) for s in seeds] for e in WALLS}


def cup_fit(data, m):
    """Per seed (ℓ_e, ℓ_s) in m of β/M − 1 = ℓ_e/H + ℓ_s P/A over the fitting cups."""
    out = []
    for k in range(len(data["bulk"])):
        rows, rhs = [], []
        for w, h in CUP_FIT:
            c = data["cups"][f"{w}x{h}"][k]
            rows.append([1 / c["h"], 4 / c["w"]])
            rhs.append(c["beta"] / m - 1)
        out.append(np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0])
    return np.array(out)


def cell(values, fmt=".4f", scale=1.0):
    return interval_text(*[v * scale for v in mean_interval(values)], fmt)


def page(data, seeds) -> str:
    m_seed = np.array(data["bulk"])
    m = float(m_seed.mean())
    lines = ["# The cup's boundary layers (random packing, frictionless walls)", "", DOC, "",
             "Regenerate: `python benchmarks/cup_layer_report.py --seeds "
             f"{len(seeds)}` (the scene's runs into out/cup_layer_runs; `--replot`: the page "
             "from results/cup_layer.json).", "",
             f"Periodic bulk (the scene's box, fully periodic): M = C11 = "
             f"{cell(m_seed)} per unit law modulus.", "",
             "| geometry | size [d] | particles | σ/ε per k | β/M − 1 | ℓ [d] |",
             "|---|---|---:|---:|---:|---:|"]
    for h, rows in data["ends"].items():
        ell = [r["h"] / D * (r["beta"] / m - 1) for r in rows]
        lines.append(f"| ends (slab, z walls) | 8 × 8 × {h}, H = {rows[0]['h'] / D:.2f} | "
                     f"{np.mean([r['particles'] for r in rows]):.0f} | "
                     f"{cell([r['beta'] for r in rows])} | "
                     f"{cell([r['beta'] / m - 1 for r in rows], '.2f', 100)} % | "
                     f"ℓ_e {cell(ell, '.3f')} |")
    for w, rows in data["sides"].items():
        ell = [r["w"] / D * (r["beta"] / m - 1) / 2 for r in rows]
        lines.append(f"| sides (column, x walls) | W = {w} × 8 × 10 | "
                     f"{np.mean([r['particles'] for r in rows]):.0f} | "
                     f"{cell([r['beta'] for r in rows])} | "
                     f"{cell([r['beta'] / m - 1 for r in rows], '.2f', 100)} % | "
                     f"ℓ_s {cell(ell, '.3f')} |")
    for key, rows in data["cups"].items():
        w_d, h_d = key.split("x")
        lines.append(f"| cup (all walls) | {w_d} × {w_d} × {h_d} | "
                     f"{np.mean([r['particles'] for r in rows]):.0f} | "
                     f"{cell([r['beta'] for r in rows])} | "
                     f"{cell([r['beta'] / m - 1 for r in rows], '.2f', 100)} % | – |")
    fit = cup_fit(data, m)
    ends_small = [np.mean([r["h"] * (r["beta"] / m - 1) for r in data["ends"][str(h)]])
                  for h in END_HEIGHTS]
    side_all = [[r["w"] * (r["beta"] / m - 1) / 2 for r in data["sides"][str(w)]] for w in SIDE_WIDTHS]
    l_e_sep = float(np.mean(ends_small))
    l_s_sep = float(np.mean(side_all))
    scene = data["cups"][f"{SCENE_BOX[1]}x{SCENE_BOX[2]}"]
    h, w = scene[0]["h"], scene[0]["w"]
    pred_fit = [layer_corrected_factor(1.0, c["h"], c["w"] ** 2, 4 * c["w"], le, ls) - 1
                for c, (le, ls) in zip(scene, fit)]
    pred_sep = [layer_corrected_factor(1.0, c["h"], c["w"] ** 2, 4 * c["w"], l_e_sep,
                                       l_s_sep) - 1 for c in scene]
    static_dev = [c["beta"] / mk - 1 for c, mk in zip(scene, m_seed)]
    lines += ["", "Layers, per seed then over the seeds (m → d):", "",
              "| from | ℓ_e [d] (ends, both) | ℓ_s [d] (one side wall) |", "|---|---:|---:|",
              f"| the slabs and the columns (mean over their sizes) | {l_e_sep / D:.3f} | "
              f"{l_s_sep / D:.3f} |",
              f"| the cups {', '.join(f'{a}×{a}×{b}' for a, b in CUP_FIT)} (least squares) | "
              f"{cell(fit[:, 0] / D, '.3f')} | {cell(fit[:, 1] / D, '.3f')} |", "",
              f"The scene's cup (8 × 8 × 10 d: H = {h / D:.2f} d, W = {w / D:.2f} d, not among "
              "the fitted cups), deviation from the periodic bulk's prediction M × Boltzmann "
              "(each seed's own M), mean ± 95 % interval over the seeds:", "",
              "| | deviation | residual against the cup-fitted layers |", "|---|---:|---:|",
              f"| predicted by the slab + column layers | {cell(pred_sep, '.2f', 100)} % | |",
              f"| predicted by the cup-fitted layers (`layer_corrected_factor`) | "
              f"{cell(pred_fit, '.2f', 100)} % | |",
              f"| static solve of the scene's cup (rigid walls) | {cell(static_dev, '.2f', 100)} % "
              f"| {cell([(1 + a) / (1 + b) - 1 for a, b in zip(static_dev, pred_fit)], '.2f', 100)} % |"]
    for e, rows in data["runs"].items():
        dev = [r["deviation"] for r in rows]
        lines.append(f"| scene run, walls {float(e):g} Pa, at 1.8 % strain | "
                     f"{cell(dev, '.2f', 100)} % | "
                     f"{cell([(1 + a) / (1 + b) - 1 for a, b in zip(dev, pred_fit)], '.2f', 100)} % |")
    lines += ["", "Per seed (deviations in %):", "",
              "| seed | M | static | run 1e8 Pa | run 1e10 Pa | predicted (cup-fitted) |",
              "|---:|---:|---:|---:|---:|---:|"]
    for k, s in enumerate(seeds):
        lines.append(f"| {s} | {m_seed[k]:.4f} | {100 * static_dev[k]:.2f} | "
                     f"{100 * data['runs']['1e+08'][k]['deviation']:.2f} | "
                     f"{100 * data['runs']['1e+10'][k]['deviation']:.2f} | "
                     f"{100 * pred_fit[k]:.2f} |")
    if "chain_cups" in data:
        dev = [c["beta"] / c["m"] - 1 for c in data["chain_cups"]]
        lines += ["", f"The chain test's cup ({' × '.join(map(str, CHAIN_BOX))} d), static "
                  "deviation from its periodic twin per seed: "
                  f"{', '.join(f'{100 * v:+.2f} %' for v in dev)} (mean "
                  f"{cell(dev, '.2f', 100)} %)."]
    return "\n".join(lines + ["", CONCLUSION]) + "\n"


DOC = __doc__.split("\n\n", 1)[1].split("\n    python")[0].strip()
CONCLUSION = """What it shows (4 seeds, measured with this script at the commit that adds it; the
static part 25 min and the 8 scene runs about 2.5 min each on 2 CPU cores shared at load
average 15–19):

- The +5.1 % of results/process.md is one packing (seed 0). Over 4 seeds the scene's cup is
  +7.3 ± 3.2 % stiffer than its periodic-bulk prediction at the default walls (1e8 Pa) and
  +8.3 ± 3.1 % with 1e10 Pa walls; the static solve between rigid walls gives +8.5 ± 3.1 %,
  within −0.2 … +0.5 % of the stiff-wall run seed by seed (so the static solve is the cup's
  oracle), and the default walls' Hertz compliance takes 0.91–1.05 % off every seed.
- The spread is the packings': seed by seed the deviation runs from +5.1 to +9.8 %
  (default walls), each seed's cup against a periodic packing of its own seed, both of 672
  particles. With 4 seeds the intervals are ±3 %, so the issue's "within 1 %" cannot be
  decided here: the cup-fitted layers predict +6.3 ± 2.0 %, a residual of +0.9 ± 3.4 %
  (default walls) and +1.8 ± 3.4 % (the geometry alone, 1e10 Pa); by √n, about 50 seeds would bring
  the interval under 1 %.
- Layers with frictionless walls are short: the cups give ℓ_e = 0.52 ± 0.19 d for the bottom
  and the plate together and ℓ_s = 0.01 ± 0.07 d a side wall, against 2.84 d of the bonded
  rigid plates of results/random_packings.md (φ = 0.524): most of that layer is the plates'
  held rotations and the packing piled against a wall that cannot slip. The slabs (z walls)
  alone give 0.33–0.43 d at H ≤ 7 d (noise beyond); the columns (x walls) are 3.8–5.8 % above the periodic
  bulk at every width from 4 to 12 d, which a layer of constant length cannot give (it
  would fall as 1/W): the same size as the bulk's own interval (±1.3 %) and the columns'
  (±2–5 %), not a resolved side layer. Added as layers, slab and column predict +11.5 %,
  beyond every measured seed: they do not add up to the cup. The 1/H + P/A model itself fits
  the four cups only to their intervals (the 6 × 6 × 6 cup 8.6 ± 1.8 % against 11.1 % from the
  fit).
- Calibrate → process (tests/scenes/test_random_cup_chain.py): material 1's G′, G″ fitted
  and divided by C44 of a 5 × 5 × 6 d random cup's periodic packing, run in that cup (158
  particles, seed 0, 1e10 Pa walls, 1.8 % strain): −0.31 … −0.64 % off the prediction with the
  sample's own walled factor (`cup.walled_strain_factor`, its layers included), +4.0 … +4.4 %
  off the periodic-bulk C11 one. So the chain is within 2 % once the layer is accounted for
  by the sample's static solve; by the ensemble's layer lengths it is not per sample (the 4
  seeds of that cup: +2.5 … +9.9 % over the bulk).
- Not done: packings settled in the container (items of issue 27 left open), more seeds."""


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--records", default="out/cup_layer_runs")
    ap.add_argument("--replot", action="store_true",
                    help="no static solves: results/cup_layer.json's (the scene's runs added "
                         "when it has none)")
    ap.add_argument("--static-only", action="store_true",
                    help="the static solves only, into results/cup_layer.json (no page)")
    args = ap.parse_args()
    seeds = list(range(args.seeds))
    data = json.loads(DATA.read_text()) if args.replot else measure(seeds, args.records)
    if args.static_only:
        DATA.write_text(json.dumps(data, indent=0))
        return
    if "chain_cups" not in data:
        data["chain_cups"] = chain_cups(seeds)
    if "runs" not in data:
        data["runs"] = runs(seeds, args.records)
    DATA.write_text(json.dumps(data, indent=0))
    text = page(data, seeds)
    (ROOT / "results" / "cup_layer.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
