"""benchmarks/bench_sweep.py --seeds: the ensemble sweep on 2 workers against the same runs one
after another, both in one run (a tiny case: 2 seeds of a 3×3×4 cubic slab at one frequency,
no warm-up): every seed's β, G′ and G″ of the sweep equal the sequential run's within 1e-10
(the speed-up itself is measured by hand on a quiet machine, results/sweep.md).

Planted once: the sequential side's seed offset by one (``packing.seed`` s + 1) on a random
slab, where seeds differ: the comparison then reports differences far above 1e-10."""

import importlib.util
import os
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sweep.py"
TINY = ["--set", "packing.kind=\"random\"", "--set", "packing.box=[3e-3,3e-3,4e-3]",
        "--set", "packing.solid_fraction=0.5", "--set", "bonds.lambda=1.2",
        "--set", "run.omega=[100.0]", "--set", "run.periods=1.5",
        "--set", "run.skip_periods=0.5"]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_sweep", BENCH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"), reason="minutes on a busy machine (a 2-worker "
                    "cluster and two child runs): set TIBPM_SLOW=1")
def test_seed_sweep_records_equal_the_runs_one_after_another(capsys):
    res = _bench().main(["--seeds", "2", "--no-warmup", *TINY])
    out = capsys.readouterr().out
    assert "2 seeds (packing.seed 0–1)" in out
    assert res["worst_difference"] <= 1e-10, out
    assert len(res["speedups"]) == 1


def test_seed_runs_are_one_per_seed_at_the_scene_frequencies():
    runs = _bench().scene_runs(["run.periods=2"], seeds=3)
    assert [sub for sub, _ in runs] == ["seed0", "seed1", "seed2"]
    assert runs[2][1] == ["run.periods=2", ("packing.seed", 2)]
    assert _bench().scene_runs([], None)[0][1][0][0] == "run.omega"
