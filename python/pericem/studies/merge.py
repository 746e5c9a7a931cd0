"""Merging the finished runs of other copies of a study into it.

A study can be split over machines that share no scheduler and no file system: copy the
study directory to each, run a disjoint part there (``pericem study run DIR --shard
K/M`` runs the samples with index = K - 1 modulo M), and merge the copies back::

    pericem study merge DIR COPY1 COPY2 ...

The same command recovers runs from any copy of the study, for example one that was
extended further (a Sobol' design is prefix-extensible, so its first rows are this
study's), or one kept when a machine was given back.

What makes a merge safe:

- the source must be the same design: same model and options, input table, sampler and
  seed, and its sample matrix must equal this study's row for row, bit for bit, over the
  rows they share (so an LHS of another size, or another seed, is refused by field);
- a sample done in both must have the same outputs: the runs are deterministic, so a
  difference means the code or the machine changed what a run gives, and the merge is
  refused with the first differing samples named (nothing is written);
- only finished (done) runs are taken; a source's failed samples stay to be run here;
- everything is one transaction on the target's store, under its coordinator lock, so
  a merge is all or nothing and cannot interleave with a running coordinator; the
  source is only read (it may even be running).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from .study import Study, StudyError

__all__ = ["MergeConflictError", "MergeSummary", "merge_study"]


class MergeConflictError(StudyError):
    """The source is another design, or a sample done in both has other outputs."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field


@dataclass(frozen=True)
class MergeSummary:
    """Counts of the source's rows: merged, already identical here, failed there (not
    taken), beyond this study's rows (extend it first to take them)."""

    source: str
    merged: int
    identical: int
    source_failed: int
    beyond: int


def _check_same_design(target: Study, source: Study) -> int:
    """The number of rows the two share; raises naming the first field that differs."""
    a, b = target.definition, source.definition
    for field in ("model", "options", "sampler", "seed"):
        if getattr(a, field) != getattr(b, field):
            raise MergeConflictError(field, f"the source has {getattr(b, field)!r}, this study {getattr(a, field)!r}")
    if a.inputs.to_list() != b.inputs.to_list():
        raise MergeConflictError(
            "inputs", "the source's input table (names, ranges or distributions) differs from this study's"
        )
    if a.sampler != "sobol" and a.n != b.n:
        # only a Sobol' design is prefix-extensible: another LHS size is another design
        raise MergeConflictError(
            "n", f"the source has n = {b.n}, this study n = {a.n} (only Sobol' designs share rows across sizes)"
        )
    shared = min(a.n_rows, b.n_rows)
    ma, mb = target.samples()[:shared], source.samples()[:shared]
    if not np.array_equal(ma, mb):
        bad = int(np.flatnonzero(np.any(ma != mb, axis=1))[0])
        raise MergeConflictError("samples", f"row {bad} of the source's sample matrix differs from this study's")
    return shared


def _source_rows(source: Study) -> list[tuple[Any, ...]]:
    with source.store_readonly() as st:
        return st.raw_rows()


def merge_study(target: Study, source: Study, *, dry_run: bool = False) -> MergeSummary:
    """Take every run done in ``source`` and not yet done in ``target`` (see module doc)."""
    if source.path.resolve() == target.path.resolve():
        raise MergeConflictError("source", "a study cannot be merged into itself")
    shared = _check_same_design(target, source)
    rows = _source_rows(source)
    with target.coordinator_lock(), target.store() as st:
        mine = {int(r[0]): r for r in st.raw_rows(limit=shared)}
        take: list[tuple[Any, ...]] = []
        identical = failed = beyond = 0
        conflicts: list[int] = []
        # raw row: idx, status, error, wall_s, worker, attempts, finished_at, inputs, outputs
        for r in rows:
            idx, status = int(r[0]), r[1]
            if idx >= shared:
                beyond += status == "done"
                continue
            if status == "failed":
                failed += 1
                continue
            if status != "done":
                continue
            here = mine[idx]
            if json.loads(here[7]) != json.loads(r[7]):
                conflicts.append(idx)  # the store's inputs disagree with its matrix
                continue
            if here[1] == "done":
                if here[8] == r[8]:
                    identical += 1
                else:
                    conflicts.append(idx)
                continue
            take.append(r)
        if conflicts:
            raise MergeConflictError(
                "outputs",
                f"{len(conflicts)} sample(s) done in both have different "
                f"results (first: {conflicts[:5]}); the runs are deterministic, "
                f"so the code or the machine differs; nothing was merged",
            )
        if take and not dry_run:
            st.put_done((r[0], r[8], r[3], f"merged:{r[4]}", r[5], r[6]) for r in take)
    return MergeSummary(str(source.path), len(take), identical, failed, beyond)
