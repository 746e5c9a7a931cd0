"""``pericem study ...`` sub-commands.

Mounting in the main CLI::

    top = parser.add_subparsers(dest="command", required=True)
    study = top.add_parser("study", help="uncertainty studies")
    add_study_subparsers(study.add_subparsers(dest="study_command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)          # every sub-command sets func -> exit code

(or ``add_study_command(top)``, which does the first two lines).  Standalone:
``python -m pericem.studies.cli create ...`` or ``main(argv)``.

Exit codes: 0 success; 1 the command ran but the study is not in the required state
(failed samples remain after ``run``, analysis blocked by failures, model unavailable,
busy study) or the local Dask cluster did not start; 2 bad input (the message names the
field and its allowed range; nothing is written) or a study folder that cannot be used
as it is: a damaged store or sample matrix (the message names the file and the
``restore`` command that rebuilds it), a read-only folder, a full disk, an unreadable
file; 141 the reader of stdout went away (``| head``), quietly (``json_output``).
Every error is one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import math
import os
import sqlite3
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from ..json_output import exit_on_closed_stdout, strict_json
from .cli_analysis import add_analysis_subparsers
from .cli_common import UsageError, check_int as _check_int, open_study as _open, parse_set as _parse_set
from .models import ModelUnavailableError, get_model, model_names
from .samplers import MAX_SOBOL_N, SAMPLERS, is_power_of_two, sobol_rows
from .study import StoreDamagedError, Study, StudyBusyError, StudyError

__all__ = ["add_study_subparsers", "add_study_command", "build_parser", "main", "UsageError"]

MAX_LHS_N = 10**7
MAX_SEED = 2**32 - 1


# ---------------------------------------------------------------------------------------
# Validation helpers
# ---------------------------------------------------------------------------------------
# ---------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------
def cmd_create(args: argparse.Namespace) -> int:
    spec = get_model(args.model)
    d = len(spec.inputs)
    if args.sampler == "oat":
        if args.n is not None:
            raise UsageError("--n", f"not used by sampler oat (its size is fixed at 2d+1 = {2 * d + 1}); leave it out")
    elif args.sampler == "sobol":
        _check_int("--n", args.n, 2, MAX_SOBOL_N)
        if not is_power_of_two(args.n):
            print(
                f"warning: --n {args.n} is not a power of two; Sobol' balance properties "
                "and the 2^k convergence prefixes prefer powers of two",
                file=sys.stderr,
            )
    else:
        _check_int("--n", args.n, 2, MAX_LHS_N)
    _check_int("--seed", args.seed, 0, MAX_SEED)
    options = _parse_set(args.set or [], spec)
    try:
        options = spec.validate_options(options)
    except ValueError as exc:
        raise UsageError("--set", str(exc)) from None
    if os.path.exists(args.dir):
        raise UsageError("DIR", f"{args.dir} already exists; choose a new directory")
    study = Study.create(args.dir, model=args.model, sampler=args.sampler, n=args.n, seed=args.seed, options=options)
    df = study.definition
    size = f"N={df.n}, {df.n_rows} runs" if df.sampler == "sobol" else f"{df.n_rows} runs"
    seed = "" if df.seed is None else f", seed {df.seed}"
    print(f"created {study.path}: model {df.model}, sampler {df.sampler} ({size}){seed}")
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .execution import SchedulerConnectError, check_scheduler_argument, run_study

    if args.workers is not None:
        _check_int("--workers", args.workers, 1, 4096)
    if args.batch is not None:
        _check_int("--batch", args.batch, 1, 1_000_000)
    if not 0 < args.connect_timeout <= 3600:
        raise UsageError("--connect-timeout", f"must be in (0, 3600] s (got {args.connect_timeout})")
    shard = _parse_shard(args.shard) if args.shard is not None else None
    study = _open(args.dir)
    try:
        check_scheduler_argument(args.scheduler)
    except SchedulerConnectError as exc:
        raise UsageError("--scheduler", str(exc)) from None
    _check_runnable(study)
    for diff in study.check_code_version():
        print(f"warning: code changed since the study was created ({diff})", file=sys.stderr)
    try:
        summary = run_study(
            study,
            scheduler=args.scheduler,
            workers=args.workers,
            batch_size=args.batch,
            retry_failed=args.retry_failed,
            progress=not args.quiet,
            connect_timeout_s=args.connect_timeout,
            shard=shard,
        )
    except SchedulerConnectError as exc:
        raise UsageError("--scheduler", str(exc)) from None
    print(
        f"{summary.done}/{summary.total} done, {summary.failed} failed, "
        f"{summary.pending} pending ({summary.ran} run now in {summary.elapsed_s:.1f} s)"
    )
    if summary.failed:
        print(f"some samples failed; see `status {args.dir}` and rerun with --retry-failed", file=sys.stderr)
        return 1
    return 0


def _check_runnable(study: Study) -> None:
    """Before the lock, the store and the cluster: the sample matrix against the
    definition's hash (``Study.samples``) and a folder the coordinator can write, so a
    damaged design or a read-only folder is refused with nothing written."""
    if not os.access(study.path, os.W_OK):
        raise UsageError(
            "DIR", f"{study.path}: the folder is read-only (the run writes its lock and the store's journal there)"
        )
    study.samples()


def _parse_shard(text: str) -> tuple[int, int]:
    try:
        k, m = (int(v) for v in text.split("/"))
    except ValueError:
        raise UsageError("--shard", f"must be K/M with integers 1 <= K <= M (got {text!r})") from None
    if not 1 <= k <= m <= 1_000_000:
        raise UsageError("--shard", f"must be K/M with 1 <= K <= M <= 1000000 (got {text!r})")
    return k, m


def cmd_merge(args: argparse.Namespace) -> int:
    from .merge import MergeConflictError, merge_study

    study = _open(args.dir)
    sources = [_open(s) for s in args.sources]
    code = 0
    for src in sources:
        try:
            m = merge_study(study, src, dry_run=args.dry_run)
        except MergeConflictError as exc:
            print(f"pericem study merge: {src.path}: {exc}", file=sys.stderr)
            code = 1
            continue
        verb = "would merge" if args.dry_run else "merged"
        print(
            f"{src.path}: {verb} {m.merged} run(s); {m.identical} already here and "
            f"identical; {m.source_failed} failed there (not taken); {m.beyond} beyond "
            f"this study's rows (extend it to take them)"
        )
    c = study.counts()
    print(f"{c.done}/{c.total} done, {c.failed} failed, {c.pending} pending")
    return code


def cmd_archive(args: argparse.Namespace) -> int:
    from .archive import ArchiveError, archive_study

    study = _open(args.dir)
    try:
        a = archive_study(study)
    except ArchiveError as exc:
        print(f"pericem study archive: error: {exc}", file=sys.stderr)
        return 1
    if a.chunk is None:
        print(f"nothing new to archive; {a.total_rows} done run(s) archived")
    else:
        print(f"wrote {a.chunk}: {a.rows} run(s); {a.total_rows} done run(s) archived")
    return 0


def cmd_restore(args: argparse.Namespace) -> int:
    from .archive import ArchiveError, archived_rows, restore_study

    study = _open(args.dir, need_store=False)
    damage = _store_damage(study)
    try:
        if damage is not None and args.dry_run:
            print(
                f"{study.results_path} is damaged ({damage}); would keep it as "
                f"{study.results_path.name}.damaged-* and restore "
                f"{len(archived_rows(study))} run(s) into a new store"
            )
            return 0
        if damage is not None:
            kept = _move_damaged_store(study)
            print(f"{study.results_path} was damaged ({damage}); kept it as {kept.name}", file=sys.stderr)
        r = restore_study(study, dry_run=args.dry_run)
    except ArchiveError as exc:
        print(f"pericem study restore: error: {exc}", file=sys.stderr)
        return 1
    verb = "would restore" if args.dry_run else "restored"
    made = " into a new store" if r.created else ""
    print(f"{verb} {r.restored} run(s){made}; {r.identical} already in the store and identical")
    if not args.dry_run:
        c = study.counts()
        print(f"{c.done}/{c.total} done, {c.failed} failed, {c.pending} pending")
    return 0


def _store_damage(study: Study) -> str | None:
    """What is wrong with the study's store (``Study.check_store``), or None when it is
    sound or absent."""
    if not study.results_path.exists():
        return None
    try:
        study.check_store()
    except StoreDamagedError as exc:
        return exc.problem
    return None


def _move_damaged_store(study: Study) -> Path:
    """Rename a damaged ``results.sqlite`` (with its ``-wal`` and ``-shm``) to
    ``results.sqlite.damaged-<time>``, under the coordinator lock, so ``restore`` can
    build a new store and nothing of the old one is lost."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    with study.coordinator_lock():
        base = study.results_path
        kept = Path(f"{base}.damaged-{stamp}")
        k = 1
        while kept.exists():
            kept, k = Path(f"{base}.damaged-{stamp}-{k}"), k + 1
        for suffix in ("-wal", "-shm", ""):
            src = Path(f"{base}{suffix}")
            if src.exists():
                os.rename(src, Path(f"{kept}{suffix}"))
    return kept


def cmd_status(args: argparse.Namespace) -> int:
    study = _open(args.dir)
    st = study.status()
    if args.json:
        print(strict_json(st, indent=2))
        return 0
    print(f"{st['path']}: model {st['model']}, sampler {st['sampler']}, n {st['n']}, seed {st['seed']}")
    print(
        f"  {st['done']}/{st['rows']} done, {st['failed']} failed, {st['pending']} pending"
        + ("  (complete)" if st["complete"] else "")
    )
    r = st["recent"]
    if r is not None:
        clock = lambda t: time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(t))  # noqa: E731
        line = (
            f"  last {r['runs']} runs finished {clock(r['first_finished'])} to "
            f"{clock(r['last_finished'])}: {r['runs_per_s']:.3g} runs/s"
        )
        if st["pending"]:
            from .execution import format_duration

            line += (
                f"; the {st['pending']} pending would take "
                f"{format_duration(r['pending_s_at_rate'])} (h:mm:ss) at that rate"
            )
        print(line)
    for e in st["first_errors"]:
        print(f"  sample {e['sample']}: {e['error']}")
    return 0


def cmd_extend(args: argparse.Namespace) -> int:
    study = _open(args.dir)
    if study.definition.sampler != "sobol":
        raise UsageError("DIR", f"only sobol studies can be extended (this one is {study.definition.sampler})")
    if 2 * study.definition.n > MAX_SOBOL_N:
        raise UsageError("DIR", f"N would exceed {MAX_SOBOL_N}")
    old = study.definition.n
    study.extend()
    d = study.definition
    print(
        f"extended {study.path}: N {old} -> {d.n} ({d.n_rows} runs, "
        f"{d.n_rows - sobol_rows(old, len(study.inputs))} new, pending)"
    )
    return 0


def cmd_adapt(args: argparse.Namespace) -> int:
    from .adaptive import TRANSFORMS, adapt_study
    from .execution import SchedulerConnectError, run_study

    if not (math.isfinite(args.target) and 0 < args.target < 1):
        raise UsageError("--target", f"must be in (0, 1) (got {args.target})")
    study = _open(args.dir)
    if study.definition.sampler != "sobol":
        raise UsageError("DIR", f"only sobol studies adapt (this one is {study.definition.sampler})")
    _check_int("--max-n", args.max_n, study.definition.n, MAX_SOBOL_N)
    if args.workers is not None:
        _check_int("--workers", args.workers, 1, 4096)
    qois = study.definition.model_spec.qois
    for q in args.qoi or []:
        if q not in qois:
            raise UsageError(
                "--qoi", f"{q!r} is not an output of model {study.definition.model!r} (one of {list(qois)})"
            )
    transform = "log" if args.log else "none"
    assert transform in TRANSFORMS
    try:
        res = adapt_study(
            study,
            args.target,
            qois=args.qoi,
            max_n=args.max_n,
            transform=transform,
            second_order=args.second_order,
            run=run_study,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.quiet,
        )
    except SchedulerConnectError as exc:
        raise UsageError("--scheduler", str(exc)) from None
    for s in res.steps:
        print(f"N = {s.n:>7} ({s.runs} runs): widest half-width {s.widest_half_width:.4f} ({s.widest})")
    print(("reached: " if res.reached else "not reached: ") + res.reason)
    return 0 if res.reached else 1


# ---------------------------------------------------------------------------------------
# Parser
# ---------------------------------------------------------------------------------------
def add_study_subparsers(subparsers: Any) -> None:
    """Add create/run/merge/archive/restore/status/extend/adapt, and the commands of
    ``cli_analysis`` (analyze ... plot), to an argparse subparsers action."""

    def add(name: str, fn: Callable[[argparse.Namespace], int], help_: str) -> Any:
        p = subparsers.add_parser(name, help=help_, description=help_)
        p.set_defaults(func=_guarded(fn, name))
        return p

    p = add("create", cmd_create, "create a study directory (samples written before any run)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--sampler", choices=SAMPLERS, required=True)
    p.add_argument(
        "--n",
        type=int,
        default=None,
        help=f"sobol: base size N (runs = N(2d+2)), 2..{MAX_SOBOL_N}; "
        f"lhs: number of runs, 2..{MAX_LHS_N}; oat: not used",
    )
    p.add_argument("--seed", type=int, default=0, help=f"0..{MAX_SEED} (default 0)")
    p.add_argument("--model", choices=model_names(), required=True)
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="model option (repeatable); value parsed as JSON if possible",
    )

    p = add("run", cmd_run, "run the samples not done yet (resumable)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--scheduler", metavar="ADDR", help="address or scheduler-file of an existing Dask scheduler")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: CPUs)")
    p.add_argument("--batch", type=int, help="samples per Dask task (default: adaptive)")
    p.add_argument(
        "--connect-timeout", type=float, default=60.0, metavar="S", help="seconds to wait for --scheduler (default 60)"
    )
    p.add_argument("--retry-failed", action="store_true", help="rerun failed samples too")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.add_argument(
        "--shard",
        metavar="K/M",
        help="run only the samples with index = K-1 modulo M (for copies of "
        "the study on other machines; `merge` joins them)",
    )

    p = add("merge", cmd_merge, "take the finished runs of copies of this study")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("sources", metavar="SOURCE", nargs="+", help="study directories")
    p.add_argument("--dry-run", action="store_true", help="count, write nothing")

    p = add("archive", cmd_archive, "append the runs done since the last archive to DIR/archive/ (for git)")
    p.add_argument("dir", metavar="DIR")

    p = add("restore", cmd_restore, "rebuild or fill DIR/results.sqlite from DIR/archive/ (first step on a clone)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--dry-run", action="store_true", help="count, write nothing")

    p = add("status", cmd_status, "done/failed/pending counts (safe while running)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--json", action="store_true")

    p = add("extend", cmd_extend, "double the Sobol' base size N, reusing finished runs")
    p.add_argument("dir", metavar="DIR")

    p = add("adapt", cmd_adapt, "run, then double N until every Sobol' index's CI half-width is <= target")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--target", type=float, required=True, help="largest allowed 95 %% CI half-width, in (0, 1)")
    p.add_argument("--qoi", action="append", metavar="NAME", help="QoI to converge (repeatable; default: every output)")
    p.add_argument("--max-n", type=int, default=16384, help="largest base size N to reach (default 16384)")
    p.add_argument("--log", action="store_true", help="analyse log(QoI) (positive QoIs)")
    p.add_argument("--second-order", action="store_true", help="include the S_ij")
    p.add_argument("--scheduler", metavar="ADDR", help="address or scheduler-file of an existing Dask scheduler")
    p.add_argument("--workers", type=int, help="LocalCluster worker processes (default: CPUs)")
    p.add_argument("--quiet", action="store_true", help="no progress line")

    add_analysis_subparsers(add)


def add_study_command(top_subparsers: Any) -> argparse.ArgumentParser:
    """Create the ``study`` command under a top-level subparsers action."""
    study = top_subparsers.add_parser("study", help="uncertainty-quantification studies")
    add_study_subparsers(study.add_subparsers(dest="study_command", required=True))
    return study


def _guarded(fn: Callable[[argparse.Namespace], int], name: str) -> Callable[[argparse.Namespace], int]:
    """Run ``fn`` and turn every expected error into one line on stderr and an exit
    code (module doc): 2 bad input or an unusable study folder or store, 1 a study in
    the wrong state or a cluster that did not start. A closed stdout
    (``BrokenPipeError``) is left to the caller, which exits quietly."""

    def run(args: argparse.Namespace) -> int:
        try:
            return fn(args)
        except BrokenPipeError:
            raise
        except Exception as exc:  # noqa: BLE001 - classified below, re-raised if unknown
            code, message = _classify(exc, args)
            if code is None:
                raise
            print(f"pericem study {name}: error: {_one_line(message)}", file=sys.stderr)
            return code

    return run


def _classify(exc: Exception, args: argparse.Namespace) -> tuple[int | None, str]:
    """(exit code, message) of an error a study command expects; (None, "") for one
    it does not (a bug: its traceback is the report)."""
    from .execution import ClusterStartError

    if isinstance(exc, (UsageError, StoreDamagedError)):
        return 2, str(exc)
    if isinstance(exc, (StudyBusyError, ModelUnavailableError, ClusterStartError)):
        return 1, str(exc)
    if isinstance(exc, StudyError):
        return 2, str(exc)
    if isinstance(exc, sqlite3.OperationalError):
        return 2, f"{_store_of(args)}: {exc}"
    if isinstance(exc, sqlite3.DatabaseError):
        hint = f"; rebuild it with `pericem study restore {args.dir}`" if hasattr(args, "dir") else ""
        return 2, f"{_store_of(args)}: damaged ({exc}){hint}"
    if isinstance(exc, OSError):
        where = exc.filename if exc.filename is not None else getattr(args, "dir", "")
        return 2, f"{where}: {exc.strerror or exc}"
    return None, ""


def _store_of(args: argparse.Namespace) -> str:
    """The results store a command's DIR names (or "the results store")."""
    d = getattr(args, "dir", None)
    return os.path.join(d, "results.sqlite") if d else "the results store"


def _one_line(message: str) -> str:
    return " ".join(message.split())


def build_parser(prog: str = "pericem study") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description="pericem uncertainty studies")
    add_study_subparsers(parser.add_subparsers(dest="study_command", required=True))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` (without the leading ``pericem study``) and run; returns exit code
    (141, quietly, when stdout's reader went away)."""
    args = build_parser().parse_args(argv)
    try:
        code = int(args.func(args))
        sys.stdout.flush()
    except BrokenPipeError:
        return exit_on_closed_stdout()
    return code


if __name__ == "__main__":
    sys.exit(main())
