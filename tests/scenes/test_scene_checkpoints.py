"""``tibpm scene run --checkpoint-every`` and ``tibpm scene resume``: a rheometer sweep stopped
right after a checkpoint (between its two frequencies; inside its second frequency; on SIGTERM
in a subprocess) and resumed writes the record an uninterrupted run writes (every variable
equal but the wall times, the scene source the original's); bad checkpoints are refused naming
what is wrong (exit 2), nothing written.

Planted faults, once each: the resume dropped the restored rows' stress arrays (zeros) and the
comparison failed on ``stress`` and the moduli; the resume inside a frequency skipped the
restore of the simulation (went on from the start state) and failed on ``stress``; the SIGTERM
handler left unset (the default kill) and the subprocess test failed on its exit code."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tibpm.scenes.checkpoints import Interval, SceneCheckpoints
from tibpm.scenes.schema import SceneError

SETS = ["packing.cells=[3, 3, 3]", "run.omega=[10.0, 30.0]", "run.periods=2.0",
        "run.skip_periods=1.0", "run.samples_per_period=16"]
ARGS = [a for s in SETS for a in ("--set", s)]
#: attributes that differ between two runs of one scene (wall times)
CLOCK_ATTRS = {"created", "wall_time_s", "host", "beta_wall_time_s", "seconds_per_step",
               "tetrahedra_rebuild_seconds"}


def test_interval_syntax():
    assert Interval.parse("10min") == Interval(600.0, "wall_s")
    assert Interval.parse("2h") == Interval(7200.0, "wall_s")
    assert Interval.parse("500") == Interval(500.0, "steps")
    assert Interval.parse("0.5s") == Interval(0.5, "sim_s")
    for bad in ("ten", "-3", "0", "2.5", "10 parsecs"):
        with pytest.raises(SceneError, match=f"--checkpoint-every {bad!r}"):
            Interval.parse(bad)


def comparable(ds):
    ds = ds.drop_vars("wall_time", errors="ignore")
    ds.attrs = {k: v for k, v in ds.attrs.items() if k not in CLOCK_ATTRS}
    return ds


def stop_after_write(monkeypatch, stop_when, message):
    """Make ``SceneCheckpoints.write`` raise KeyboardInterrupt(message) after a checkpoint
    for which ``stop_when(rows, sim, within)`` holds; returns the original write."""
    original = SceneCheckpoints.write

    def write_then_stop(self, phase, rows, sim=None, within=None, samples=None):
        original(self, phase, rows, sim, within, samples)
        if stop_when(rows, sim, within):
            raise KeyboardInterrupt(message)

    monkeypatch.setattr(SceneCheckpoints, "write", write_then_stop)
    return original


@pytest.fixture(scope="module")
def whole(taichi, tmp_path_factory):
    """The uninterrupted run's record (a Dataset)."""
    import xarray as xr

    from tibpm.cli.main import main

    out = tmp_path_factory.mktemp("whole")
    assert main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(out)] + ARGS) == 0
    return xr.load_dataset(out / "oscillatory_shear.nc")


def test_stopped_and_resumed_sweep_writes_the_uninterrupted_record(whole, tmp_path, capsys,
                                                                    monkeypatch):
    import xarray as xr

    from tibpm.cli.main import main

    original = stop_after_write(monkeypatch, lambda rows, sim, within: sim is None,
                                "stopped after the first checkpoint between frequencies")
    out = tmp_path / "stopped"
    rc = main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(out),
               "--checkpoint-every", "1"] + ARGS)
    assert rc != 0 and "interrupted" in capsys.readouterr().err
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / "oscillatory_shear.checkpoint.npz"
    with np.load(checkpoint) as npz:
        assert len(json.loads(str(npz["meta"]))["rows"]) == 1
    with xr.open_dataset(out / "oscillatory_shear.nc") as partial:
        assert partial.attrs["partial"] == 1 and partial.sizes["omega"] == 1

    # bad checkpoints: refused by name, exit 2, the partial record untouched
    before = (out / "oscillatory_shear.nc").read_bytes()
    data = checkpoint.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 3])
    assert main(["scene", "resume", str(tmp_path / "cut.npz"), "--quiet"]) == 2
    assert "truncated or corrupt" in capsys.readouterr().err
    with np.load(checkpoint) as npz:
        arrays = {k: npz[k] for k in npz.files}
    meta = json.loads(str(arrays["meta"]))
    arrays["meta"] = np.array(json.dumps({**meta, "format_version": 99}))
    np.savez(tmp_path / "v99.npz", **arrays)
    assert main(["scene", "resume", str(tmp_path / "v99.npz"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "format version 99" in err and "Traceback" not in err
    assert (out / "oscillatory_shear.nc").read_bytes() == before
    assert not list(tmp_path.glob("*.nc"))

    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    assert not checkpoint.exists(), "the checkpoint of a finished run is left behind"
    resumed = xr.load_dataset(out / "oscillatory_shear.nc")
    assert resumed.attrs["partial"] == 0 and resumed.sizes["omega"] == 2
    xr.testing.assert_identical(comparable(whole), comparable(resumed))


@pytest.mark.parametrize("override, why", [
    ("packing.cells=[4, 4, 4]", "alters the sample ([packing])"),
    ("law.k_e=1000.0", "alters the sample ([law])"),
    ("bonds.lambda=1.1", "alters the sample ([bonds])"),
    ("run.omega=[10.0, 100.0]", "changes the run")])
def test_resume_refuses_a_set_that_changes_the_scene(tmp_path, capsys, override, why):
    """``tibpm scene resume CKPT --set KEY=VALUE``: a key that changes the checkpoint's scene
    (one that alters the sample, or the run whose rows and state it holds) is refused naming
    the key and why, exit 2, before Taichi starts, nothing written; a --set that leaves the
    scene as it was passes, and an unknown key is named.

    Planted fault, once: the refusal left out of ``scene resume``; the test failed (the
    resume went on into the runner, which raised on this checkpoint's made-up phase)."""
    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint
    from tibpm.scenes.rerun import refuse_changing_overrides
    from tibpm.scenes.loader import load_scene

    scene = load_scene("oscillatory_shear", SETS)
    checkpoint = SceneCheckpoints(tmp_path / "oscillatory_shear.checkpoint.npz", None,
                                  scene).write({"beta": None, "done": []}, [])
    before = checkpoint.read_bytes()
    assert main(["scene", "resume", str(checkpoint), "--quiet", "--set", override]) == 2
    err = capsys.readouterr().err
    key = override.split("=")[0]
    assert f"--set {override}: {key} {why}" in err and "cannot honour" in err, err
    assert f"tibpm scene run oscillatory_shear --set {override}" in err, err
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == [checkpoint.name]
    assert checkpoint.read_bytes() == before

    state = read_scene_checkpoint(checkpoint)
    refuse_changing_overrides(state, ["run.periods=2.0", "packing.cells=[3, 3, 3]"])  # as saved
    with pytest.raises(SceneError, match="unknown key packing.colour"):
        refuse_changing_overrides(state, ["packing.colour=1"])


def test_stopped_inside_a_frequency_and_resumed(whole, tmp_path, capsys, monkeypatch):
    """A checkpoint every 8 steps; the run stopped after the first one inside the second
    frequency (the Simulation's state and the samples so far in it) resumes to the same
    record, its scene source the original scene's."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    original = stop_after_write(monkeypatch,
                                lambda rows, sim, within: sim is not None and len(rows) == 1,
                                "stopped inside the second frequency")
    out = tmp_path / "stopped"
    assert main(["scene", "run", "oscillatory_shear", "--quiet", "--out", str(out),
                 "--checkpoint-every", "8"] + ARGS) != 0
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / "oscillatory_shear.checkpoint.npz"
    state = read_scene_checkpoint(checkpoint)
    assert len(state["rows"]) == 1 and state["within"]["key"] == {"omega": 30.0}
    assert 1 < len(state["within"]["samples"]["stress"]) < 2 * 16
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "oscillatory_shear.nc")
    assert resumed.attrs["scene_source"] == whole.attrs["scene_source"]
    xr.testing.assert_identical(comparable(whole), comparable(resumed))


def test_sigterm_writes_a_checkpoint_and_the_partial_record(whole, tmp_path, capsys):
    """``tibpm scene run`` in a subprocess, sent SIGTERM once its first frequency is done,
    stops at its next step batch or phase boundary with exit 143, the checkpoint and the
    partial record written, and a message saying how to resume; the resume gives the
    uninterrupted record. Bounded: the subprocess is killed after 600 s."""
    import xarray as xr

    from tibpm.cli.main import main

    out = tmp_path / "signalled"
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-m", "tibpm.cli.main", "scene", "run",
                             "oscillatory_shear", "--arch", "cpu", "--out", str(out)] + ARGS,
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(root)})
    deadline = time.monotonic() + 600
    try:
        for line in proc.stderr:   # the progress lines
            if "ω =" in line:      # the first frequency is done
                proc.send_signal(signal.SIGTERM)
                break
            assert time.monotonic() < deadline, "no frequency done in 600 s"
        err = proc.stderr.read()
        rc = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    checkpoint = out / "oscillatory_shear.checkpoint.npz"
    assert rc == 143, err
    assert "stopped by SIGTERM" in err and f"tibpm scene resume {checkpoint}" in err, err
    with xr.open_dataset(out / "oscillatory_shear.nc") as partial:
        assert partial.attrs["partial"] == 1
        assert partial.attrs["status"].startswith("interrupted: SIGTERM")
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "oscillatory_shear.nc")
    xr.testing.assert_identical(comparable(whole), comparable(resumed))


PROCESS = {"extrusion": ["packing.cells=[2,2,6]", "packing.radius=0.5e-3",
                         "run.compress_time=0.005", "run.hold_time=0.02",
                         "run.hold_mass_scaling=1.0", "run.samples=25", "run.wall_modulus=1e9",
                         "run.vtk=false"],
           "gravity_flow": ["packing.cells=[2,2,10]", "run.duration=0.2", "run.samples=20",
                            "run.vtk=false"],
           "free_vibration": ["packing.cells=[3,2,2]", "run.samples=40"],
           "squeeze_flow": ["packing.cells=[4,4,4]", "packing.radius=1.25e-3",
                            "run.final_gap_ratio=0.9", "run.samples=20",
                            'run.material="bonds"']}


#: three squeezes of 64 particles with the flowing nodal term: 30-100 s on 2 shared cores
SLOW_SQUEEZE = pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"),
                                  reason="three squeeze runs, 30-100 s: set TIBPM_SLOW=1")


def process_args(name):
    return [a for s in PROCESS[name] for a in ("--set", s)]


@pytest.fixture(scope="module")
def whole_process(taichi, tmp_path_factory):
    """``{scene: the uninterrupted run's record}``, each run once."""
    import xarray as xr

    from tibpm.cli.main import main

    records = {}

    def record(name):
        if name not in records:
            out = tmp_path_factory.mktemp(f"whole_{name}")
            assert main(["scene", "run", name, "--quiet", "--out", str(out)]
                        + process_args(name)) == 0
            records[name] = xr.load_dataset(out / f"{name}.nc")
        return records[name]
    return record


@pytest.mark.parametrize("name, stop_in", [("extrusion", "compression"), ("extrusion", "hold"),
                                           ("gravity_flow", "flow"),
                                           ("free_vibration", "vibration"),
                                           pytest.param("squeeze_flow", "squeeze",
                                                        marks=SLOW_SQUEEZE)])
def test_process_scene_stopped_in_a_phase_and_resumed(whole_process, tmp_path, capsys,
                                                      monkeypatch, name, stop_in):
    """A scene of time-stepped phases (extrusion: compression then hold; gravity_flow: one
    flow; free_vibration; squeeze_flow, whose tetrahedra are rebuilt every few steps) stopped
    after its first checkpoint inside a phase resumes to the uninterrupted record: its rows
    and snapshots so far are restored with the simulation.

    Planted faults, once each: the snapshots' lists left out of the checkpoint; the extrusion
    stopped in its hold resumed with 4 snapshots of 5 and the comparison failed. The flowing
    nodal term's host state (its next rebuild's step, its rebuild count) left out of the
    checkpoint: the squeeze failed."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    original = stop_after_write(monkeypatch,
                                lambda rows, sim, within: within["key"]["phase"] == stop_in,
                                f"stopped in the {stop_in}")
    out = tmp_path / "stopped"
    assert main(["scene", "run", name, "--quiet", "--out", str(out),
                 "--checkpoint-every", "50"] + process_args(name)) != 0
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / f"{name}.checkpoint.npz"
    assert read_scene_checkpoint(checkpoint)["within"]["key"] == {"phase": stop_in}
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / f"{name}.nc")
    assert resumed.attrs["partial"] == 0
    xr.testing.assert_identical(comparable(whole_process(name)), comparable(resumed))


PERIODIC = {"static": ["packing.cells=[3,3,3]", "run.periods=2.0"],
            "oscillatory": ["packing.cells=[3,3,3]", "run.mode=oscillatory",
                            "run.omega=[0.6, 632.0]", "run.periods=2.0"]}


@pytest.mark.parametrize("mode, stop_in", [("static", "volumetric"),
                                           ("oscillatory", 632.0)])
def test_periodic_cell_stopped_in_a_run_and_resumed(taichi, tmp_path, capsys, monkeypatch,
                                                    mode, stop_in):
    """The periodic cell (static mode: three elastic runs, simple shear, volumetric, uniaxial
    strain; oscillatory mode: one run per frequency) stopped after its first checkpoint
    inside its second run resumes to the uninterrupted record: the first run's factors or
    row come from the checkpoint, the second run's state and samples so far too."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    sets = [a for s in PERIODIC[mode] for a in ("--set", s)]
    whole_out = tmp_path / "whole"
    assert main(["scene", "run", "periodic_cell", "--quiet", "--out", str(whole_out)]
                + sets) == 0
    whole_ds = xr.load_dataset(whole_out / "periodic_cell.nc")
    field = "mode" if mode == "static" else "omega"
    original = stop_after_write(
        monkeypatch, lambda rows, sim, within: within is not None
        and within["key"][field] == stop_in, f"stopped in {stop_in}")
    out = tmp_path / "stopped"
    assert main(["scene", "run", "periodic_cell", "--quiet", "--out", str(out),
                 "--checkpoint-every", "50"] + sets) != 0
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / "periodic_cell.checkpoint.npz"
    state = read_scene_checkpoint(checkpoint)
    assert state["within"]["key"][field] == stop_in and state["step"] > 0
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "periodic_cell.nc")
    assert resumed.attrs["partial"] == 0
    xr.testing.assert_identical(comparable(whole_ds), comparable(resumed))


SIZES = ["run.particles=[64, 125]", "run.diameters=[1.0e-3, 0.8e-3]",
         "run.seeds=2", "run.periods=1.5", "run.skip_periods=0.5"]


@pytest.mark.skipif(not os.environ.get("TIBPM_SLOW"),
                    reason="eight random-packing runs, 270 s on 2 shared cores: set TIBPM_SLOW=1")
def test_size_convergence_stopped_in_a_run_and_resumed(taichi, tmp_path, capsys, monkeypatch):
    """size_convergence (two resolutions × two seeds, each an oscillating compression run)
    stopped after its first checkpoint inside the second resolution's second seed resumes to
    the uninterrupted record: the first resolution's row and that resolution's first seed
    come from the checkpoint, the run under way's state and samples too."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    sets = [a for s in SIZES for a in ("--set", s)]
    whole_out = tmp_path / "whole"
    assert main(["scene", "run", "size_convergence", "--quiet", "--out", str(whole_out)]
                + sets) == 0
    whole_ds = xr.load_dataset(whole_out / "size_convergence.nc")
    original = SceneCheckpoints.write

    def write_then_stop(self, phase, rows, sim=None, within=None, samples=None):
        original(self, phase, rows, sim, within, samples)
        if within is not None and len(rows) == 1 and len(phase["seed_rows"]) == 1:
            raise KeyboardInterrupt("stopped in the second resolution's second seed")

    monkeypatch.setattr(SceneCheckpoints, "write", write_then_stop)
    out = tmp_path / "stopped"
    assert main(["scene", "run", "size_convergence", "--quiet", "--out", str(out),
                 "--checkpoint-every", "50"] + sets) != 0
    monkeypatch.setattr(SceneCheckpoints, "write", original)
    checkpoint = out / "size_convergence.checkpoint.npz"
    state = read_scene_checkpoint(checkpoint)
    assert len(state["rows"]) == 1 and len(state["phase"]["seed_rows"]) == 1 and state["step"]
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "size_convergence.nc")
    assert resumed.attrs["partial"] == 0
    xr.testing.assert_identical(comparable(whole_ds), comparable(resumed))


def _killed_run(scene: str, args: list, tmp_path: Path, ready, late: str) -> int:
    """``tibpm scene run SCENE --out tmp_path/killed ARGS`` in a subprocess, killed with
    SIGKILL as soon as ``ready()`` (polled every 10 ms; ``late`` the message past 600 s);
    its return code."""
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.Popen([sys.executable, "-m", "tibpm.cli.main", "scene", "run", scene,
                             "--arch", "cpu", "--quiet", "--out", str(tmp_path / "killed")]
                            + args, cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(root)})
    deadline = time.monotonic() + 600
    try:
        while not ready():
            assert proc.poll() is None, "the run ended before it was killed"
            assert time.monotonic() < deadline, late
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return proc.returncode


def test_sigkill_between_checkpoints_and_resumed(whole, tmp_path, capsys):
    """``tibpm scene run --checkpoint-every 8`` in a subprocess, killed with SIGKILL (no
    handler runs: nothing but the last checkpoint is left) once it has written a checkpoint
    inside a frequency, resumes to the uninterrupted record. Bounded: 600 s.

    Planted fault, once: the resume inside a frequency went on from the frequency's start
    (its restore skipped); the comparison failed on ``stress``."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    out = tmp_path / "killed"
    checkpoint = out / "oscillatory_shear.checkpoint.npz"
    returncode = _killed_run("oscillatory_shear", ["--checkpoint-every", "8"] + ARGS, tmp_path,
                             lambda: checkpoint.exists()
                             and read_scene_checkpoint(checkpoint)["within"],
                             "no checkpoint inside a frequency in 600 s")
    assert returncode == -signal.SIGKILL
    assert not (out / "oscillatory_shear.nc").exists()   # no handler wrote a partial record
    state = read_scene_checkpoint(checkpoint)
    assert state["step"] > 0 and state["within"] is not None
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "oscillatory_shear.nc")
    xr.testing.assert_identical(comparable(whole), comparable(resumed))


def test_process_scene_killed_between_checkpoints_and_resumed(whole_process, tmp_path, capsys):
    """The extrusion (two phases, walls, a Maxwell law) run with ``--checkpoint-every 50`` in a
    subprocess, killed with SIGKILL once its first checkpoint is on disk, resumes to the
    uninterrupted record. Why this stands for every scene: a SIGKILL runs no handler, so what
    it leaves is the last checkpoint written (a ``.part`` file renamed over the previous one:
    a kill while writing leaves the previous one whole) and no record; its resume is the
    resume from that checkpoint, which the tests above check for every scene, stopped right
    after it. Bounded: 600 s (the run takes ~10 s here).

    Planted fault, once: the flowing phases' resume went on from the phase's start (the
    restore in ``run_batches`` skipped): the comparison failed (54 rows for 53)."""
    import xarray as xr

    from tibpm.cli.main import main
    from tibpm.scenes.checkpoints import read_scene_checkpoint

    out = tmp_path / "killed"
    checkpoint = out / "extrusion.checkpoint.npz"
    returncode = _killed_run("extrusion", ["--checkpoint-every", "50"]
                             + process_args("extrusion"), tmp_path, checkpoint.exists,
                             "no checkpoint in 600 s")
    assert returncode == -signal.SIGKILL
    assert not (out / "extrusion.nc").exists()   # no handler wrote a partial record
    state = read_scene_checkpoint(checkpoint)
    assert state["step"] > 0 and state["within"] is not None
    assert main(["scene", "resume", str(checkpoint), "--quiet"]) == 0, capsys.readouterr().err
    resumed = xr.load_dataset(out / "extrusion.nc")
    assert resumed.attrs["partial"] == 0
    xr.testing.assert_identical(comparable(whole_process("extrusion")), comparable(resumed))
