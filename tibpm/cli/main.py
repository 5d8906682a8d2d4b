"""The ``tibpm`` command line: scenes, record analysis and calibration."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _parser():
    p = argparse.ArgumentParser(prog="tibpm", description=(
        "Viscoelastic bonded particle model on Taichi: run scenes, analyse records, calibrate "
        "bond laws on rheometer data."))
    p.add_argument("--version", action="version", version=f"tibpm {_version()}")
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
        sp.add_argument("scene", metavar="NAME|PATH", nargs="?" if name == "run" else None,
                        help="scene name or TOML file")
        sp.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="SECTION.KEY=VALUE",
                        help="override a scene value (TOML syntax: run.omega=[1.0, 10.0]); "
                             "repeatable")
        if name == "run":
            sp.add_argument("--from-record", metavar="RECORD.nc",
                            help="rerun the scene stored in a record (instead of NAME|PATH)")
            sp.add_argument("--out", default="out", metavar="DIR",
                            help="directory for the record (default: ./out)")
            sp.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan", "gpu"),
                            help="Taichi arch (default: cpu)")
            sp.add_argument("--quiet", action="store_true", help="no progress lines")
            sp.add_argument("--checkpoint-every", metavar="INTERVAL",
                            help="write OUT/NAME.checkpoint.npz at the end of a phase once "
                                 "INTERVAL has passed: 10min, 2h (wall time), 500 (steps), "
                                 "0.5s (simulated seconds)")
    rs = ssub.add_parser("resume", help="go on with a run from its checkpoint",
                         description="Resume a scene run from OUT/NAME.checkpoint.npz and write "
                                     "the record an uninterrupted run writes (beside it).")
    rs.add_argument("checkpoint", metavar="CHECKPOINT.npz")
    rs.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan", "gpu"),
                    help="Taichi arch (default: cpu)")
    rs.add_argument("--quiet", action="store_true", help="no progress lines")
    rs.add_argument("--checkpoint-every", metavar="INTERVAL",
                    help="go on checkpointing (as scene run --checkpoint-every)")
    rs.add_argument("--set", dest="overrides", action="append", default=[],
                    metavar="SECTION.KEY=VALUE",
                    help="refused when it changes the checkpoint's scene (the checkpoint holds "
                         "the sample and the run so far as they were): start a new run instead")

    an = sub.add_parser("analyze", help="print the summary of a record and plot it",
                        description="Print the status of a record of any scene (or sweep), "
                                    "then its measured values beside the exact ones (a "
                                    "rheometer's ω, G′, G″ ÷ β and the law's); write a PNG.")
    an.add_argument("record", metavar="RECORD.nc")
    an.add_argument("--plot", metavar="PNG", help="PNG path (default: RECORD.png)")

    sub.add_parser("calibrate", add_help=False, help="fit a bond law to rheometer data "
                                                     "(tibpm calibrate --help); several files "
                                                     "or --scheduler: one dask task per file")
    sub.add_parser("calibrate-time", add_help=False,
                   help="fit a Maxwell law to relaxation, creep or force-curve data "
                        "(tibpm calibrate-time --help)")

    from tibpm.cli.sweep import add_arguments as sweep_arguments

    sweep_arguments(sub.add_parser(
        "sweep", help="run a scene for every combination of swept keys on dask.distributed",
        description="Every combination of the --over values is one task on a LocalCluster "
                    "(or the scheduler at --scheduler); the records are joined into one. "
                    "Run again, it runs only the tasks whose record is missing."))
    return p


def _version() -> str:
    from tibpm import __version__

    return __version__


# exit codes, one convention for every command (README: "Exit codes")
EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_UNSTABLE = 0, 1, 2, 3
EXIT_INTERRUPTED, EXIT_BROKEN_PIPE = 130, 141


def _err(msg: str, code: int = EXIT_BAD_INPUT) -> int:
    print(f"tibpm: error: {msg}", file=sys.stderr, flush=True)
    return code


def _warn(msg: str):
    print(f"tibpm: warning: {msg}", file=sys.stderr, flush=True)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        if argv and argv[0] == "calibrate":
            from tibpm.cli import calibrate_batch
            from tibpm.cli.calibrate import main as calibrate_main

            if calibrate_batch.is_batch(argv[1:]):
                return calibrate_batch.main(argv[1:])
            return calibrate_main(argv[1:])
        if argv and argv[0] == "calibrate-time":
            from tibpm.cli.calibrate_time import main as calibrate_time_main

            return calibrate_time_main(argv[1:])
        args = _parser().parse_args(argv)
        if args.command == "scene":
            return _scene(args)
        if args.command == "analyze":
            return _analyze(args)
        if args.command == "sweep":
            from tibpm.cli.sweep import main as sweep_main

            return sweep_main(args)
    except KeyboardInterrupt as exc:
        return _err(_kept(exc, "interrupted"), EXIT_INTERRUPTED)
    except BrokenPipeError:  # the reader went away (tibpm scene list | head -1)
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    return EXIT_OK


def _silence_stdout():
    """Point stdout at /dev/null so that the flush at exit does not fail again."""
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):  # stdout without a file descriptor (a test's capture)
        pass


def _kept(exc: BaseException, what: str) -> str:
    """``what``, and where the partial record of the stopped run is (or that none is)."""
    if not hasattr(exc, "record_path"):
        return what
    if exc.record_path is None:
        return f"{what}\nno record was written"
    return f"{what}\nthe partial record (its status attribute says why) is in {exc.record_path}"


def _scene(args) -> int:
    from tibpm.scenes import RUNNERS
    from tibpm.scenes.loader import SceneError, packaged_scenes

    if args.action == "list":
        local = sorted(Path("scenes").glob("*.toml")) if Path("scenes").is_dir() else []
        print("packaged scenes:")
        import textwrap
        import tomllib

        for name, path in packaged_scenes().items():
            with open(path, "rb") as fh:
                desc = " ".join(str(tomllib.load(fh).get("description", "")).split())
            print(f"  {name:20s} {textwrap.shorten(desc, 100, placeholder=' …')}")
        if local:
            print("in ./scenes:")
            for p in local:
                print(f"  {p.stem}")
        return EXIT_OK
    try:  # the scene first: a refusal (a packing beyond memory) comes before Taichi starts
        scene = _import_taichi(getattr(args, "quiet", False), then=lambda: _load(args))
    except SceneError as exc:
        return _err(str(exc))
    if args.action == "resume":
        args.out, args.from_record = str(Path(args.checkpoint).parent), None
    runner = RUNNERS[scene.runner]
    if args.action == "describe":
        try:
            terms = runner.describe_terms(scene)
        except SceneError as exc:
            return _err(str(exc))
        print(f"# scene {scene.name} (runner {scene.runner}) from {scene.source}")
        for text in scene.warnings:
            print(f"# warning: {text}")
        for text in scene.notes:
            print(f"# note: {text}")
        print(scene.to_toml())
        from tibpm.scenes import kernel_material
        from tibpm.scenes.build import network_summary

        network = None if kernel_material.given(scene) else network_summary(scene)
        if network is not None:
            print(f"# bonded network: {network}")
        print("# force terms compiled and run:")
        for term in terms:
            print(f"#   - {term}")
        return EXIT_OK
    return _run_scene(args, scene, runner)


def _import_taichi(quiet: bool, then=None):
    """Call ``then()`` (if given), then import Taichi, with its banner (wherever it is first
    imported) on stderr (nowhere when ``quiet``): stdout holds only what tibpm prints
    (``tibpm scene describe X > my.toml`` is a valid TOML file). Returns what ``then`` did."""
    import os

    from tibpm.runtime import stdout_silenced

    if "taichi" in sys.modules:
        return then() if then else None
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no descriptor 1: nothing to keep clean
        saved = None
    try:
        if saved is not None:
            os.dup2(2, 1)
        with stdout_silenced(quiet):
            done = then() if then else None
            import taichi  # noqa: F401
        return done
    finally:
        sys.stdout.flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)


def _load(args):
    from tibpm.scenes.loader import SceneError, load_scene, load_scene_text

    if args.action == "resume":
        from tibpm.scenes.checkpoints import read_scene_checkpoint
        from tibpm.scenes.rerun import refuse_changing_overrides

        args.resumed = read_scene_checkpoint(args.checkpoint)
        refuse_changing_overrides(args.resumed, args.overrides)
        return load_scene_text(args.resumed["scene_toml"],
                               args.resumed.get("scene_source", args.checkpoint),
                               name=args.resumed["scene_name"])
    if args.action == "run" and args.from_record:
        if args.scene:
            raise SceneError(f"give a scene ({args.scene!r}) or --from-record, not both")
        from tibpm.scenes.rerun import scene_from_record

        return scene_from_record(args.from_record, args.overrides)
    if not args.scene:
        raise SceneError("give a scene NAME|PATH (or --from-record RECORD.nc)")
    return load_scene(args.scene, args.overrides)


def _run_scene(args, scene, runner) -> int:
    from tibpm.io.record import OutputError, prepare_output, record_path
    from tibpm.scenes.loader import SceneError
    from tibpm.scenes.build import instability_message

    try:
        prepare_output(args.out)
    except OutputError as exc:
        return _err(str(exc))
    target = record_path(args.out, scene)
    if args.from_record and target.resolve() == Path(args.from_record).resolve():
        scene.name += "_rerun"  # never overwrite the record being rerun
        target = record_path(args.out, scene)
    for text in scene.warnings:
        _warn(text)
    if not args.quiet:
        for text in scene.notes:
            print(f"tibpm: note: {text}", file=sys.stderr, flush=True)
    if args.action == "run" and target.exists():
        _warn(f"{target} exists: this run replaces it (--out DIR keeps both)")
    from tibpm.runtime import init_taichi, stdout_silenced

    try:
        with stdout_silenced(args.quiet):  # the Taichi banner and start line
            init_taichi(arch=args.arch)
    except (RuntimeError, ValueError) as exc:
        return _err(f"--arch {args.arch}: {exc}")
    from tibpm.engine import InstabilityError

    quiet_runner = {"echo": None} if "echo" in runner.run_keywords else {}
    try:
        hooks = _checkpoint_hooks(args, scene, runner)
    except SceneError as exc:
        return _err(str(exc))
    from tibpm.scenes.checkpoints import SIGNAL_EXIT, StopRequested, stop_on_signals

    try:
        with stop_on_signals(hooks.get("checkpoints")):
            path = runner.run(scene, args.out, progress=not args.quiet, **quiet_runner, **hooks)
    except StopRequested as exc:
        return _err(_kept(exc, f"stopped by {exc.signal_name}; the checkpoint is in "
                               f"{exc.checkpoint}; go on with: tibpm scene resume "
                               f"{exc.checkpoint}"), SIGNAL_EXIT[exc.signal_name])
    except InstabilityError as exc:
        return _err(_kept(exc, instability_message(exc, scene)), EXIT_UNSTABLE)
    except SceneError as exc:
        return _err(_kept(exc, str(exc)))
    if Path(path).resolve() != target.resolve():
        return _err(f"the record could not be written to {target}; it is in {path}",
                    EXIT_FAILED)
    _print_summary(path)
    print(f"record written: {path}")
    return EXIT_OK


def _checkpoint_hooks(args, scene, runner) -> dict:
    """``{"checkpoints": SceneCheckpoints}`` for ``--checkpoint-every`` or a resume, else {}."""
    from tibpm.scenes.checkpoints import Interval, SceneCheckpoints, checkpoint_path
    from tibpm.scenes.loader import SceneError

    every, resumed = args.checkpoint_every, getattr(args, "resumed", None)
    if "checkpoints" not in runner.run_keywords and every is None and resumed is None:
        return {}
    if "checkpoints" not in runner.run_keywords:
        raise SceneError(f"scene {scene.name} (runner {scene.runner}) takes no checkpoints yet")
    interval = Interval.parse(every) if every is not None else None
    return {"checkpoints": SceneCheckpoints(checkpoint_path(args.out, scene), interval, scene,
                                            resumed)}


def _print_summary(path):
    """The summary ``tibpm analyze`` prints of the record at ``path``."""
    from tibpm.analysis.record_views import summary
    from tibpm.io.record import dask_unimported, load_record

    with dask_unimported():
        print(summary(load_record(path)), flush=True)


def _analyze(args) -> int:
    import xarray as xr

    from tibpm.analysis.record_views import nothing_to_plot, plot_record, summary

    path = Path(args.record)
    if not path.exists():
        return _err(f"record {str(path)!r} does not exist")
    try:
        ds = xr.open_dataset(path).load()
    except (OSError, ValueError) as exc:
        return _err(f"{path}: not a readable netCDF record ({exc})")
    if "scene_runner" not in ds.attrs:
        return _err(f"{path}: not a tibpm record (no scene_runner attribute)")
    print(summary(ds), flush=True)
    png = Path(args.plot) if args.plot else path.with_suffix(".png")
    why = nothing_to_plot(ds)
    if why:
        print(f"{why}: no plot")
        return EXIT_OK
    try:
        plot_record(ds, png)
    except OSError as exc:
        return _err(f"--plot {str(png)!r}: cannot write the plot ({exc.strerror or exc})",
                    EXIT_FAILED)
    print(f"plot written: {png}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
