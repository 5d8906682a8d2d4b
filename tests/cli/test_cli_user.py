"""What a user meets at the command line: no tracebacks, clear doubts, small ones.

Ctrl-C in calibrate, an unwritable ``analyze --plot``, a broken pipe; calibrate's warnings on
doubtful data; ``--version``; the Taichi banner under ``--quiet``; E′/E″ in compression
progress; "no closed form" in size_convergence; ``law.file`` against the scene's folder;
``--set`` errors naming the override."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tibpm.analysis import viscoelastic as ve

SMALL_RHEOMETER = ["packing.cells=[3, 3, 3]", "run.omega=[10.0]", "run.periods=2.0",
                   "run.skip_periods=1.0", "run.samples_per_period=16"]
TIBPM = [sys.executable, "-c", "import sys; from tibpm.cli.main import main; sys.exit(main())"]


def _sets(items):
    return [a for s in items for a in ("--set", s)]


def _table(path, rows, header="omega [rad/s], G' [Pa], G'' [Pa]"):
    lines = ([header] if header else []) + [", ".join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return str(path)


def _material1(n=12):
    w = np.geomspace(0.6, 632.4, n)
    gp, gpp = ve.moduli("maxwell", ve.MATERIAL_1, w)
    return list(zip(w, gp, gpp))


# ----------------------------------------------------------------------------- no tracebacks
def test_ctrl_c_in_calibrate_is_a_clean_exit_130(tmp_path, capsys, monkeypatch):
    from tibpm.cli import calibrate
    from tibpm.cli.main import main

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(calibrate, "_fit", interrupted)
    rc = main(["calibrate", _table(tmp_path / "m1.csv", _material1()), "--law", "burgers"])
    err = capsys.readouterr().err
    assert rc == 130 and "interrupted" in err and "Traceback" not in err


def test_broken_pipe_gives_no_traceback():
    # `tibpm scene list | head -1` with a reader that is already gone: every write fails
    read_end, write_end = os.pipe()
    os.close(read_end)
    try:
        proc = subprocess.run(TIBPM + ["scene", "list"], stdout=write_end,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    finally:
        os.close(write_end)
    assert proc.returncode == 141, proc.stderr
    assert "Traceback" not in proc.stderr and "BrokenPipe" not in proc.stderr, proc.stderr


def test_version(capsys):
    from tibpm import __version__
    from tibpm.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"tibpm {__version__}"


@pytest.fixture(scope="module")
def small_record(taichi, tmp_path_factory):
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear

    scene = load_scene("oscillatory_shear", SMALL_RHEOMETER)
    return oscillatory_shear.run(scene, tmp_path_factory.mktemp("small"), progress=False,
                                 echo=None)


def test_analyze_unwritable_plot_is_a_clean_error(small_record, capsys):
    from tibpm.cli.main import main

    rc = main(["analyze", str(small_record), "--plot", "/proc/nope/x.png"])
    cap = capsys.readouterr()
    assert rc == 1 and "/proc/nope/x.png" in cap.err and "Traceback" not in cap.err
    assert "record of scene oscillatory_shear (runner oscillatory_shear): complete" in cap.out


# ----------------------------------------------------------------------------- calibrate doubts
def _calibrate_warnings(capsys, argv):
    from tibpm.cli.main import main

    rc = main(["calibrate"] + argv)
    err = capsys.readouterr().err
    return rc, [ln for ln in err.splitlines() if "warning" in ln]


def test_calibrate_warns_on_duplicate_frequencies_naming_the_lines(tmp_path, capsys):
    rows = _material1()
    rows.insert(4, rows[3])
    rc, warns = _calibrate_warnings(capsys, [_table(tmp_path / "d.csv", rows), "--law",
                                             "maxwell", "--arms", "2"])
    assert rc == 0
    dup = [w for w in warns if "appears 2 times" in w]
    assert len(dup) == 1 and "line 5" in dup[0] and "line 6" in dup[0], warns


def test_calibrate_warns_when_all_points_share_one_frequency(tmp_path, capsys):
    rows = [(1.0, 100.0 * (1 + 0.01 * n), 50.0) for n in range(6)]
    rc, warns = _calibrate_warnings(capsys, [_table(tmp_path / "one.csv", rows), "--law",
                                             "burgers"])
    assert any("one frequency" in w for w in warns), warns


def test_calibrate_says_what_it_assumed_for_a_headerless_file(tmp_path, capsys):
    rc, warns = _calibrate_warnings(capsys, [_table(tmp_path / "h.csv", _material1(),
                                                    header=None), "--law", "maxwell",
                                             "--arms", "2"])
    assert rc == 0 and any("no header" in w and "rad/s" in w and "[Pa]" in w for w in warns)


def test_calibrate_warns_on_a_large_rmsd(tmp_path, capsys):
    # a Burgers law over the whole of material 1: a poor fit (tens of %)
    rc, warns = _calibrate_warnings(capsys, [_table(tmp_path / "m1.csv", _material1(20)),
                                             "--law", "burgers"])
    assert rc == 0 and any("RMSD" in w and "does not describe" in w for w in warns), warns
    # a good fit says nothing
    rc, warns = _calibrate_warnings(capsys, [_table(tmp_path / "m1.csv", _material1(20)),
                                             "--law", "maxwell", "--arms", "4"])
    assert rc == 0 and warns == []


def test_calibrate_bad_data_is_exit_2(tmp_path, capsys):
    from tibpm.cli.main import main

    rc = main(["calibrate", str(tmp_path / "missing.csv"), "--law", "burgers"])
    assert rc == 2 and "missing.csv" in capsys.readouterr().err


# ----------------------------------------------------------------------------- small ones
def test_quiet_keeps_the_taichi_banner_off_stdout(tmp_path):
    proc = subprocess.run(TIBPM + ["scene", "run", "free_vibration", "--quiet", "--set",
                                   "run.duration=0.0002", "--out", str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "[Taichi]" not in proc.stdout, proc.stdout
    lines = proc.stdout.strip().splitlines()   # the record's summary, then where it is
    assert lines[0] == "record of scene free_vibration (runner free_vibration): complete"
    assert lines[-1] == f"record written: {tmp_path / 'free_vibration.nc'}"


def test_compression_progress_says_e_prime(taichi, tmp_path, capsys):
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import oscillatory_shear

    scene = load_scene("oscillatory_shear", SMALL_RHEOMETER + ["run.mode=compression"])
    oscillatory_shear.run(scene, tmp_path, progress=True, echo=None)
    err = capsys.readouterr().err
    line = [ln for ln in err.splitlines() if "rad/s:" in ln]
    assert line and "E′ =" in line[0] and "E″ =" in line[0] and "G′" not in line[0]


def test_size_convergence_says_no_closed_form():
    from tibpm.scenes.loader import load_scene
    from tibpm.scenes import size_convergence

    scene = load_scene("size_convergence")
    row = {k: 1.0 for k in ("particles", "particles_nominal", "diameter", "bonds",
                            "free_particles", "plate_distance", "plate_area", "modulus", "loss",
                            "residual", "inertia", "mass_scaling", "time_step", "steps",
                            "omega1", "wall")}
    row["analytic"] = float("nan")
    rows = [size_convergence.ensemble_row([row])]
    text = size_convergence.table(size_convergence.make_record(scene, rows, "complete", 1.0))
    assert "no closed form" in text and "nan" not in text.split("\n")[2]


def test_law_file_is_taken_from_the_scene_files_folder(tmp_path, monkeypatch):
    from tibpm.io.paramfile import write_params
    from tibpm.scenes.loader import SceneError, load_scene

    folder = tmp_path / "study"
    folder.mkdir()
    write_params(folder / "p.toml", "elastic", {"k": 3.0e6})
    (folder / "s.toml").write_text('scene = "free_vibration"\n[law]\nfile = "p.toml"\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    write_params(elsewhere / "p.toml", "elastic", {"k": 9.0e6})
    monkeypatch.chdir(elsewhere)          # a p.toml here must not win over the scene's own
    assert load_scene(str(folder / "s.toml")).law_params["k"] == 3.0e6
    # given with --set, a relative law.file is the user's: the working directory
    sc = load_scene(str(folder / "s.toml"), ["law.file=p.toml"])
    assert sc.law_params["k"] == 9.0e6
    with pytest.raises(SceneError, match="nope.toml"):
        load_scene("free_vibration", ["law.file=nope.toml"])


@pytest.mark.parametrize("override, needle", [
    ("run.omegaa=[1.0]", "unknown key run.omegaa"),
    ("rn.omega=[1.0]", "unknown section [rn]"),
    ("run.omega=[-1.0]", "expected a value > 0"),
])
def test_set_errors_name_the_override_not_the_packaged_file(capsys, override, needle):
    from tibpm.cli.main import main

    assert main(["scene", "describe", "oscillatory_shear", "--set", override]) == 2
    err = capsys.readouterr().err
    assert f"--set {override}" in err and needle in err
    assert "oscillatory_shear.toml" not in err


# ----------------------------------------------------------------------------- the notebook
def test_notebook_finds_the_main_record_from_its_own_folder(tmp_path, monkeypatch):
    from tibpm.analysis.record_summary import MAIN_RECORD, find_record

    monkeypatch.delenv("TIBPM_RECORD", raising=False)
    nb_folder = tmp_path / "tibpm" / "notebooks"
    nb_folder.mkdir(parents=True)
    monkeypatch.chdir(nb_folder)          # jupyter runs a notebook in its own folder
    with pytest.raises(FileNotFoundError, match="TIBPM_RECORD"):
        find_record()
    rec = tmp_path / MAIN_RECORD           # where the README's main job writes it
    rec.parent.mkdir()
    rec.write_bytes(b"")
    assert find_record() == rec
    monkeypatch.setenv("TIBPM_RECORD", str(tmp_path / "other.nc"))
    with pytest.raises(FileNotFoundError, match="other.nc"):
        find_record()
