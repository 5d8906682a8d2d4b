"""``tibpm scene describe`` and ``tibpm scene run`` share one validation path: the same clean
message (naming the bad value) and exit 2 for a bad scene, before any work."""

import pytest

FREE = 'scene = "free_vibration"\n'
CELL = 'scene = "periodic_cell"\n'
MAXWELL_BULK = '[volumetric_law]\nname = "maxwell"\nk = [1e4]\nmu = [1.0]\nk_e = 1e3\n'

BAD_SCENES = {
    "empty STL": (FREE + '[[wall]]\nkind = "mesh"\nstl = "empty.stl"\n', "empty.stl"),
    "text named .stl": (FREE + '[[wall]]\nkind = "mesh"\nstl = "text.stl"\n', "text.stl"),
    "contacts without model": (FREE + "[contacts]\nskin = 1e-4\n", "contacts.model"),
    "rolling without friction": (FREE + '[contacts]\nmodel = "hertz"\n[rolling]\n'
                                        "stiffness = 1.0\n", "rolling.friction"),
    "linear contacts without k_n": (FREE + '[contacts]\nmodel = "linear"\n', "k_n"),
    "Kelvin-Voigt bulk law": (CELL + '[volumetric]\nkind = "nodal"\n[volumetric_law]\n'
                                     'name = "kelvin_voigt"\nk = 1e4\nmu = 1.0\n',
                              "kelvin_voigt"),
    "bulk law with bond kind": (CELL + '[volumetric]\nkind = "bonds"\n' + MAXWELL_BULK,
                                "volumetric.kind = 'nodal' (got 'bonds')"),
    "bulk law without volumetric": (CELL + MAXWELL_BULK, "needs a [volumetric] section"),
}


def _scene_file(tmp_path, text):
    (tmp_path / "empty.stl").write_bytes(b"")
    (tmp_path / "text.stl").write_text("not an STL file\n")
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("action", ["describe", "run"])
@pytest.mark.parametrize("name", sorted(BAD_SCENES))
def test_describe_and_run_refuse_a_bad_scene_alike(name, action, tmp_path, capsys):
    from tibpm.cli.main import main

    text, named = BAD_SCENES[name]
    argv = ["scene", action, _scene_file(tmp_path, text)]
    rc = main(argv + (["--out", str(tmp_path / "out")] if action == "run" else []))
    cap = capsys.readouterr()
    assert rc == 2, cap
    assert cap.err.startswith("tibpm: error: ") and named in cap.err, cap.err
    assert "Traceback" not in cap.err and "# scene" not in cap.out
    assert not list(tmp_path.glob("out/*.nc"))


@pytest.mark.parametrize("action", ["describe", "run"])
def test_an_orifice_wider_than_the_cup_is_refused_by_both(action, tmp_path, capsys):
    from tibpm.cli.main import main

    argv = ["scene", action, "gravity_flow", "--set", "run.orifice=1.0"]
    rc = main(argv + (["--out", str(tmp_path)] if action == "run" else []))
    err = capsys.readouterr().err
    assert rc == 2 and "run.orifice = 1 m" in err and "Traceback" not in err


def test_describe_writes_only_toml_on_stdout(tmp_path):
    import subprocess
    import sys
    import tomllib

    code = "import sys; from tibpm.cli.main import main; sys.exit(main())"
    proc = subprocess.run([sys.executable, "-c", code, "scene", "describe", "free_vibration"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "[Taichi]" not in proc.stdout
    assert tomllib.loads(proc.stdout)["scene"] == "free_vibration"


@pytest.mark.parametrize("name", ["text named .stl", "Kelvin-Voigt bulk law"])
def test_a_bad_stl_file_or_bulk_law_is_refused_before_taichi_is_imported(name, tmp_path):
    """The refusal comes from the scene's load, before anything imports Taichi (no banner
    before the message; Taichi not in the process's modules)."""
    import subprocess
    import sys

    text, named = BAD_SCENES[name]
    code = ("import sys; from tibpm.cli.main import main; rc = main(sys.argv[1:]); "
            "print('taichi' in sys.modules); sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code, "scene", "describe",
                           _scene_file(tmp_path, text)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert named in proc.stderr and "[Taichi]" not in proc.stderr, proc.stderr
    assert proc.stdout.strip() == "False"
