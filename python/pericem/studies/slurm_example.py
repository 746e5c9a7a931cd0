"""Running a study on a SLURM (or PBS) cluster with dask-jobqueue.

dask-jobqueue is *not* a dependency of pericem; this module imports it only when
:func:`slurm_client` is called.  Install it on the login node (``pip install
dask-jobqueue``); pericem must be importable on the compute nodes too (same environment,
shared file system).

Why this shape: the coordinator (this script, on the login node or in a small job) is
the only writer of ``results.sqlite``, so the study directory only needs to be on the
coordinator's disk; compute nodes receive sample rows and return results through Dask.
Killing the coordinator or losing SLURM jobs is safe: rerun the same script and only
unfinished samples run again.

Example, 240,000 column runs (S2, N = 10,000) on 20 nodes of 32 cores::

    pericem study create s2-column --sampler sobol --n 10000 --seed 1 --model column
    python -m pericem.studies.slurm_example s2-column --jobs 20 --cores 32 \\
        --walltime 04:00:00 --queue compute --account myproject

Equivalent by hand (any dask-jobqueue cluster class, e.g. ``PBSCluster``)::

    from dask_jobqueue import SLURMCluster
    from distributed import Client
    from pericem.studies import Study, run_study

    cluster = SLURMCluster(
        cores=32, processes=32,          # 32 worker processes of cores/processes = 1 thread
        memory="120GB", walltime="04:00:00", queue="compute", account="myproject",
        job_extra_directives=["--exclusive"],
        job_script_prologue=["source ~/venvs/pericem/bin/activate",
                             "export OMP_NUM_THREADS=1"],
    )
    cluster.scale(jobs=20)               # or cluster.adapt(minimum_jobs=1, maximum_jobs=20)
    with Client(cluster) as client:
        run_study(Study.open("s2-column"), client=client, batch_size=4)

Alternatively start a scheduler yourself (``dask scheduler --scheduler-file
$HOME/sched.json``), submit ``dask worker --scheduler-file $HOME/sched.json --nthreads 1
--nworkers 32`` as SLURM jobs, and run ``pericem study run DIR --scheduler
$HOME/sched.json`` (``--scheduler`` accepts an address or a scheduler-file path).

``batch_size``: a column run takes seconds, so small batches (1-8) balance load best; the
adaptive default (no ``--batch``) also works.  Set
``distributed.scheduler.allowed-failures`` in the Dask config if preemptible nodes may
kill the same task several times.
"""

from __future__ import annotations

import argparse
from typing import Any, Sequence

__all__ = ["slurm_client", "main"]


def slurm_client(
    *,
    jobs: int,
    cores: int,
    memory: str,
    walltime: str,
    queue: str | None = None,
    account: str | None = None,
    prologue: Sequence[str] = (),
) -> tuple[Any, Any]:
    """A started ``SLURMCluster`` (single-threaded worker per core) and its ``Client``."""
    try:
        from dask_jobqueue import SLURMCluster
    except ImportError as exc:  # pragma: no cover - optional dependency
        raise ImportError("this example needs dask-jobqueue: pip install dask-jobqueue") from exc
    from distributed import Client

    cluster = SLURMCluster(
        cores=cores,
        processes=cores,
        memory=memory,
        walltime=walltime,
        queue=queue,
        account=account,
        job_script_prologue=["export OMP_NUM_THREADS=1", *prologue],
    )
    cluster.scale(jobs=jobs)
    return cluster, Client(cluster)


def main(argv: Sequence[str] | None = None) -> int:  # pragma: no cover - needs SLURM
    from .execution import run_study
    from .study import Study

    p = argparse.ArgumentParser(description="run a pericem study on SLURM via dask-jobqueue")
    p.add_argument("dir")
    p.add_argument("--jobs", type=int, default=4)
    p.add_argument("--cores", type=int, default=32)
    p.add_argument("--memory", default="120GB")
    p.add_argument("--walltime", default="04:00:00")
    p.add_argument("--queue")
    p.add_argument("--account")
    p.add_argument("--batch", type=int, default=None)
    p.add_argument("--retry-failed", action="store_true")
    a = p.parse_args(argv)
    cluster, client = slurm_client(
        jobs=a.jobs, cores=a.cores, memory=a.memory, walltime=a.walltime, queue=a.queue, account=a.account
    )
    try:
        s = run_study(Study.open(a.dir), client=client, batch_size=a.batch, retry_failed=a.retry_failed)
    finally:
        client.close()
        cluster.close()
    return 0 if s.complete else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
