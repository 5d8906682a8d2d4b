"""``tibpm sweep``: its options and the command (:mod:`tibpm.study.scene_sweep` does the work)."""

from __future__ import annotations

import sys
from pathlib import Path


def add_arguments(p):
    """The ``tibpm sweep`` options."""
    p.add_argument("scene", metavar="NAME|PATH", help="scene name or TOML file")
    p.add_argument("--over", action="append", default=[], metavar="SECTION.KEY=V1,V2,...",
                   help="a swept key and its values (TOML values: run.omega=1.0,10.0; "
                        "'packing.cells=[4,4,5],[4,4,6]'); repeatable: every combination runs")
    p.add_argument("--seeds", type=int, metavar="N",
                   help="an ensemble of N random packings (packing.seed from the scene's seed "
                        "on; or --set 'packing.seed=[1,2,3]'): the record adds the mean and "
                        "95 %% interval over the seeds of every measured value")
    p.add_argument("--set", dest="overrides", action="append", default=[],
                   metavar="SECTION.KEY=VALUE", help="override a scene value for every task")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running dask scheduler (tls://HOST:8786 with the --tls-* files; "
                        "tcp://HOST:8786 only on a trusted network); default: a LocalCluster "
                        "on 127.0.0.1")
    add_tls_options(p)
    p.add_argument("--workers", type=int, metavar="N",
                   help="LocalCluster worker processes (default: the CPU count)")
    p.add_argument("--out", default="out", metavar="DIR",
                   help="directory for the task records and the joined record (default: ./out)")
    p.add_argument("--arch", default="cpu", choices=("cpu", "cuda", "vulkan", "gpu"),
                   help="Taichi arch on the workers (default: cpu)")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="extra attempts of a failed task (default: 2)")
    p.add_argument("--checkpoint-every", metavar="INTERVAL",
                   help="each task checkpoints into OUT/tasks/TASK.checkpoint.npz at this "
                        "interval (10min, 2h: wall time; 500: steps; 0.5s: simulated time) "
                        "and logs to OUT/tasks/TASK.log; a task whose worker died resumes "
                        "from its checkpoint on another worker, as does a task of the same "
                        "sweep run again (OUT must be reachable from every worker)")
    p.add_argument("--timeout", type=float, metavar="S",
                   help="give up when no task finishes for S seconds (default: never)")
    p.add_argument("--quiet", action="store_true", help="no progress line")


def add_tls_options(p):
    """The client's TLS files for a ``tls://`` scheduler (default: Dask's configuration,
    ``distributed.comm.tls.*``)."""
    p.add_argument("--tls-ca-file", metavar="PEM",
                   help="the CA certificate that signed the scheduler's and workers' certificates")
    p.add_argument("--tls-cert", metavar="PEM", help="this client's certificate (signed by the CA)")
    p.add_argument("--tls-key", metavar="PEM",
                   help="this client's private key (when not in the --tls-cert file)")


def tls_files(args) -> dict:
    """The ``--tls-*`` options as :func:`tibpm.study.cluster.connect`'s keywords."""
    return {"tls_ca_file": args.tls_ca_file, "tls_cert": args.tls_cert, "tls_key": args.tls_key}


def main(args, stream=None) -> int:
    """Run ``tibpm sweep``: 0 when the joined record is written, 1 when tasks failed (their
    records are kept: run the same command again), 2 on bad input, 130 on Ctrl-C (saying
    which records it kept)."""
    import time

    from tibpm.io.record import OutputError, check_output
    from tibpm.scenes.loader import SceneError
    from tibpm.study.cluster import StudyError, connect, describe_client
    from tibpm.study.scene_sweep import check_checkpoints, plan_sweep, run_sweep

    t_start = time.perf_counter()
    stream = stream or sys.stderr
    planned = []
    try:
        plan = plan_sweep(args.scene, args.overrides, args.over, args.seeds)  # bad keys
        planned = plan[2]
        check_checkpoints(planned, args.checkpoint_every)  # stop first
        check_output(args.out)  # so does an output place that cannot take the records
        with connect(args.scheduler, args.workers, **tls_files(args)) as client:
            if not args.quiet:
                print(describe_client(client), file=stream, flush=True)
            res = run_sweep(client, args.scene, args.over, args.overrides, args.out, args.arch,
                            args.retries, args.timeout, not args.quiet, stream, args.seeds,
                            t_start=t_start, checkpoint_every=args.checkpoint_every,
                            plan=plan)
    except (SceneError, StudyError, OutputError) as exc:
        print(f"tibpm: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"tibpm: error: interrupted; {kept_records(planned, args.out)}", file=sys.stderr)
        return 130
    o = res.outcome
    n = o.unit_counts()
    print(f"{n['total']} record(s): {n['done'] - n['existed']} run, {n['existed']} existed, "
          f"{n['failed']} failed; {o.wall_time:.1f} s", file=stream)
    if not o.complete:
        for key, err in o.failed.items():
            print(f"  failed: {key}: {err}", file=sys.stderr)
        print(f"tibpm: error: {n['failed']} record(s) failed; "
              f"{kept_records(res.tasks, args.out)}", file=sys.stderr)
        return 1
    print(f"record written: {res.path}")
    return 0


def kept_records(tasks, out) -> str:
    """Which of the sweep's ``tasks`` have a finished record in ``OUT/tasks`` (kept), how many
    are missing, and the command that runs only the missing ones."""
    from tibpm.study.scene_sweep import record_is_valid

    folder = (Path(out) / "tasks").resolve()
    kept = [t.name for t in tasks if record_is_valid(folder / f"{t.name}.nc", t.scene)]
    text = f"{len(kept)} of {len(tasks)} records are kept in {folder}"
    if kept:
        text += " (" + ", ".join(kept[:6]) + (", …" if len(kept) > 6 else "") + ")"
    return text + ("; run the same command again to run only the missing ones"
                   if len(kept) < len(tasks) else "; run the same command again to join them")
