"""The ``tibpm`` command line: scenes, record analysis and calibration."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _parser():
    p = argparse.ArgumentParser(prog="tibpm", description=(
        "Viscoelastic bonded particle model on Taichi: run scenes, analyse records, calibrate "
        "bond laws on rheometer data."))
    sub = p.add_subparsers(dest="command", required=True)

    scene = sub.add_parser("scene", help="list, describe and run scenes",
                           description="Scenes are TOML files: scenes/NAME.toml in the working "
                                       "directory or a scene packaged with tibpm.")
    ssub = scene.add_subparsers(dest="action", required=True)
    ssub.add_parser("list", help="list the scenes that NAME can refer to",
                    description="List the packaged scenes and those in ./scenes.")
    for name, text in (("describe", "show the parsed scene and the force terms it will run"),
                       ("run", "run a scene and write its netCDF record")):
        sp = ssub.add_parser(name, help=text, description=text)
        sp.add_argument("scene", metavar="NAME|PATH", help="scene name or TOML file")
        sp.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE",
                        help="override a scene value (TOML syntax: run.omega=[1.0, 10.0]); "
                             "repeatable")
        if name == "run":
            sp.add_argument("--out", default="out", metavar="DIR",
                            help="directory for the record (default: ./out)")
            sp.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan", "gpu"),
                            help="Taichi arch (default: cpu)")
            sp.add_argument("--quiet", action="store_true", help="no progress lines")

    an = sub.add_parser("analyze", help="print the moduli table of a record and plot it",
                        description="Print ω, G′, G″ (simulated ÷ β and analytic) and the error "
                                    "of a rheometer record; write a log–log PNG.")
    an.add_argument("record", metavar="RECORD.nc")
    an.add_argument("--plot", metavar="PNG", help="PNG path (default: RECORD.png)")

    sub.add_parser("calibrate", add_help=False, help="fit a bond law to rheometer data "
                                                     "(tibpm calibrate --help); several files "
                                                     "or --scheduler: one dask task per file")

    from .study.scene_sweep import add_arguments as sweep_arguments

    sweep_arguments(sub.add_parser(
        "sweep", help="run a scene for every combination of swept keys on dask.distributed",
        description="Every combination of the --over values is one task on a LocalCluster "
                    "(or the scheduler at --scheduler); the records are joined into one. "
                    "Run again, it runs only the tasks whose record is missing."))
    return p


def _err(msg: str, code: int = 2) -> int:
    print(f"tibpm: error: {msg}", file=sys.stderr)
    return code


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "calibrate":
        from .analysis.calibrate import main as calibrate_main
        from .study import batch_calibrate

        if batch_calibrate.is_batch(argv[1:]):
            return batch_calibrate.main(argv[1:])
        return calibrate_main(argv[1:])
    args = _parser().parse_args(argv)
    try:
        if args.command == "scene":
            return _scene(args)
        if args.command == "analyze":
            return _analyze(args)
        if args.command == "sweep":
            from .study.scene_sweep import main as sweep_main

            return sweep_main(args)
    except KeyboardInterrupt:
        return _err("interrupted", 130)
    return 0


def _scene(args) -> int:
    from .scene import SceneError, load_scene, packaged_scenes, runner_registry

    if args.action == "list":
        local = sorted(Path("scenes").glob("*.toml")) if Path("scenes").is_dir() else []
        print("packaged scenes:")
        import tomllib

        for name, path in packaged_scenes().items():
            with open(path, "rb") as fh:
                desc = " ".join(str(tomllib.load(fh).get("description", "")).split())
            print(f"  {name:20s} {desc[:100]}")
        if local:
            print("in ./scenes:")
            for p in local:
                print(f"  {p.stem}")
        return 0
    try:
        scene = load_scene(args.scene, args.overrides)
    except SceneError as exc:
        return _err(str(exc))
    runner = runner_registry()[scene.runner]
    if args.action == "describe":
        print(f"# scene {scene.runner} from {scene.source}")
        print(scene.to_toml())
        print("# force terms compiled and run:")
        for term in runner.force_terms(scene):
            print(f"#   - {term}")
        return 0
    from .model import InstabilityError
    from .runtime import init_taichi

    try:
        init_taichi(arch=args.arch)
    except (RuntimeError, ValueError) as exc:
        return _err(f"--arch {args.arch}: {exc}")
    try:
        path = runner.run(scene, args.out, progress=not args.quiet)
    except InstabilityError as exc:
        return _err(f"{exc}\nthe record up to then is in {Path(args.out).resolve()}", 3)
    except SceneError as exc:
        return _err(str(exc))
    print(f"record written: {path}")
    return 0


def _analyze(args) -> int:
    import xarray as xr

    from .analysis.records import moduli_table, plot_moduli

    path = Path(args.record)
    if not path.exists():
        return _err(f"record {str(path)!r} does not exist")
    try:
        ds = xr.open_dataset(path).load()
    except (OSError, ValueError) as exc:
        return _err(f"{path}: not a readable netCDF record ({exc})")
    if "storage_modulus" not in ds:
        return _err(f"{path}: not a rheometer record (no storage_modulus variable)")
    print(moduli_table(ds))
    png = Path(args.plot) if args.plot else path.with_suffix(".png")
    plot_moduli(ds, png)
    print(f"plot written: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
