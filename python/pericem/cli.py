"""The `pericem` command line. Exit codes: 0 success, 1 a verification check failed or a
run failed numerically, 2 bad input (message names the field and allowed range; no
output is written)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .json_output import exit_on_closed_stdout, strict_json
from .output_directory import OutputDirectory, resolve


def _cmd_verify(a) -> int:
    from . import verify

    recs = verify.run(a.cases or None)
    if a.json:
        print(strict_json([r.as_dict() for r in recs], indent=1))
    else:
        print(verify.table(recs))
    return 0 if all(r.passed is not False for r in recs) else 1


def _cmd_calibrate(a) -> int:
    """Calibrate into --file or the per-user data folder (coefficients.py): exit 2 for a
    bad target before any work, 1 when a coefficient could not be calibrated and
    --allow-uncalibrated is not given (nothing written), else 0. The records go to
    stdout either way, the notes to stderr."""
    import os

    from . import calibrate, coefficients

    target = a.file if a.file is not None else coefficients.user_path(a.neighbours)
    try:
        coefficients.check_target(
            target, a.neighbours, what="--file" if a.file is not None else "the per-user data folder's file"
        )
    except ValueError as e:
        print(f"pericem: {e}", file=sys.stderr)
        return 2
    res = calibrate.run(target, neighbours=a.neighbours, spacing=a.spacing, allow_uncalibrated=a.allow_uncalibrated)
    print(strict_json(res.records, indent=1))
    for name, why in res.uncalibrated.items():
        print(f"pericem: {name} could not be calibrated: {why}", file=sys.stderr)
    if res.write_error:
        print(
            f"pericem: --file {res.path}: cannot be written ({res.write_error}); the records are above", file=sys.stderr
        )
        return 2
    if not res.written:
        print(
            f"pericem: nothing written ({res.path} is unchanged); give --allow-uncalibrated to write the file "
            f"with {', '.join(res.uncalibrated)} marked calibrated = false",
            file=sys.stderr,
        )
        return 1
    print(f"pericem: wrote {res.path}", file=sys.stderr)
    env = os.environ.get("PERICEM_COEFFICIENTS")
    if env and Path(env).absolute() != res.path:
        print(f"pericem: note: PERICEM_COEFFICIENTS={env} is set, so runs use that file, not this one", file=sys.stderr)
    return 0


def _note_coefficients(neighbours) -> None:
    """Tell a run's user (stderr, before the run) which coefficient file it uses when
    that is not the packaged one (`coefficients.notes`); the uncalibrated coefficients
    are in the run's summary (`_uncalibrated`)."""
    from . import coefficients

    for line in coefficients.notes(coefficients.provenance(neighbours)):
        print(f"pericem: {line}", file=sys.stderr)


def _uncalibrated(coefficients_record: dict) -> dict:
    """The summary's entry on uncalibrated coefficients: each with its reason, or null."""
    from . import coefficients

    return {"uncalibrated_coefficients": coefficients.uncalibrated_line(coefficients_record)}


def _lattice_argument(name: str):
    """argparse type for a lattice field, checked as the deck checks it (argparse's
    message names the option; the check's gives the allowed values)."""
    from .deck import LATTICE_FIELDS, DeckError

    field = LATTICE_FIELDS[name]

    def parse(raw: str):
        try:
            value = field.kind(raw)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {field.kind.__name__}, got {raw!r}") from None
        try:
            field.check(name, value)
        except DeckError as e:
            raise argparse.ArgumentTypeError(str(e).removeprefix(f"{name}: ")) from None
        return value

    return parse


def _run_deck(deck) -> dict:
    from . import coefficients
    from .scenarios import bending, shrinkage_cylinder, tension

    coeffs = coefficients.values(neighbours=deck.neighbours)
    if deck.scenario == "bending":
        r = bending.run(
            deck.spacing, deck.neighbours, coefficients=coeffs, penalty_beta=deck.solver.get("penalty_beta", 1e3)
        )
        summary = {
            k: r[k] for k in ("spacing", "force", "deflection", "slope", "slope_timoshenko", "slope_bending_only")
        }
    elif deck.scenario == "tension":
        r = tension.run(
            deck.spacing, deck.neighbours, penalty_beta=deck.solver.get("penalty_beta", 1e3), coefficients=coeffs
        )
        summary = {k: r[k] for k in ("E_interior", "nu_interior", "E_from_reaction")} | {"lattice": r["lattice"]}
    else:
        r = shrinkage_cylinder.run(
            deck.spacing, deck.neighbours, alpha=deck.material.d_alpha or 0.002, coefficients=coeffs
        )
        summary = {k: r[k] for k in ("r_i", "h", "max_rel_error")}
    return {"summary": summary, "result": r["result"], "spec": r["spec"]}


def _parse_sets(pairs: list[str]) -> tuple[dict, dict]:
    """--set name=value for the column: material inputs (table units) or options, each
    read and checked by the deck's field (`deck.parse_set_value`, the syntax and check
    `study create --set` uses too), the material together with its degradation
    (`deck.check_material`)."""
    from .deck import COLUMN_FIELDS, LATTICE_FIELDS, MATERIAL_FIELDS, DeckError, check_material, parse_set_value

    option_fields = {**LATTICE_FIELDS, **COLUMN_FIELDS}
    material, options = {}, {}
    for item in pairs or []:
        if "=" not in item:
            raise DeckError(f"--set {item!r}: expected name=value")
        name, raw = item.split("=", 1)
        field = MATERIAL_FIELDS.get(name) or option_fields.get(name)
        if field is None:
            raise DeckError(
                f"--set {name}: unknown; allowed: {', '.join(sorted(MATERIAL_FIELDS) + sorted(option_fields))}"
            )
        if name in MATERIAL_FIELDS:
            material[name] = field.parse(f"--set {name}", raw)  # checked below, with the degradation
        else:
            options[name] = parse_set_value(field, f"--set {name}", raw)
    return check_material(material, prefix="--set "), options


def _input_error_line(e: Exception) -> str:
    """One line for bad input; the core's own messages already begin 'invalid input'."""
    msg = str(e)
    return f"pericem: {msg}" if msg.startswith("invalid input") else f"pericem: invalid input: {msg}"


def _deck_output(a, deck) -> OutputDirectory:
    """The checked output folder of `pericem run DECK`: --out if given (it wins over the
    deck's [output].directory, and the run says so when they differ), else the deck's
    directory resolved against the deck's folder, else out/<scenario> in the working
    directory (output_directory.py)."""
    base = Path(a.deck).absolute().parent
    if a.out is not None:
        if deck.output_directory is not None and resolve(deck.output_directory, base) != resolve(a.out):
            print(
                f"pericem: --out {a.out} wins over the deck's [output].directory {deck.output_directory}",
                file=sys.stderr,
            )
        return OutputDirectory.checked(a.out, flag="--out", overwrite=a.overwrite, deck=a.deck)
    if deck.output_directory is not None:
        return OutputDirectory.checked(
            deck.output_directory, flag="[output].directory", overwrite=a.overwrite, base=base, deck=a.deck
        )
    return OutputDirectory.checked(Path("out") / deck.scenario, flag="--out", overwrite=a.overwrite, deck=a.deck)


def _run_column_to(
    out: OutputDirectory | None,
    material: dict,
    options: dict,
    snapshots=(),
    every=None,
    cycles: bool = False,
    fields: bool = True,
) -> dict:
    """One column run; with `out`, its directory (scenarios/column_output.py)."""
    from .materials import NOMINAL
    from .scenarios import column, column_output

    m = NOMINAL.with_(**material)
    keep = out is not None and fields
    extra = {"keep_fields": keep, "snapshot_every_cycles": every if keep else None}
    sp = column.spec(m, snapshots if keep else (), cycles, **extra, **options)
    from .coupled import run_coupled

    r = run_coupled(sp)
    if out is None:
        return column_output.summary(m, options, r)
    return out.write(lambda tmp: column_output.write_run(tmp, sp, m, options, r, cycles=cycles), "pericem run column")


def _cmd_run_column(a) -> int:
    from .deck import COLUMN_FIELDS, DeckError, FloatList
    from .materials import NOMINAL
    from .scenarios import column

    try:
        material, options = _parse_sets(a.set)
        column.spec(NOMINAL.with_(**material), **options)  # validates the combination
        t_max = options.get("t_max", column.DEFAULTS["t_max"])
        snaps = FloatList(0.0, COLUMN_FIELDS["t_max"].hi).check("--snapshot", list(a.snapshot or []))
        for t in snaps:
            if not 0.0 < t <= t_max:
                raise DeckError(f"--snapshot: {t!r} out of range; allowed: (0, t_max = {t_max:g}]")
        if (snaps or a.cycles) and not a.out:
            raise DeckError("--snapshot and --cycles write files: give --out DIR")
        out = OutputDirectory.checked(a.out, flag="--out", overwrite=a.overwrite) if a.out is not None else None
    except (DeckError, ValueError) as e:
        print(_input_error_line(e), file=sys.stderr)
        return 2
    _note_coefficients(options.get("neighbours"))
    s = _run_column_to(out, material, options, sorted(snaps), cycles=a.cycles)
    out = {
        "t_f": s["t_f"],
        "t_F": s["t_F"],
        "criterion": s["criterion"],
        "censored": s["censored"],
        "preload_broken": s["preload_broken"],
        "failure_mode": s["failure_mode"],
        "flaw_points": s["flaw"]["points"],
        "flaw_area": s["flaw"]["area"],
        **s["stats"],
        **_uncalibrated(s["provenance"]["coefficients"]),
    }
    if a.json:
        print(strict_json(out))
    else:
        for k, v in out.items():
            print(f"{k:>18}: {v}")
    return 0


def _cmd_run(a) -> int:
    from .deck import DeckError, load
    from .output import write_vtu

    if a.deck == "column":
        return _cmd_run_column(a)
    if a.set or a.snapshot or a.cycles:
        print(
            "pericem: invalid input: --set, --snapshot and --cycles apply to `pericem run column` only "
            "(in a deck: [material], [column] and [output])",
            file=sys.stderr,
        )
        return 2
    try:
        deck = load(a.deck)
    except DeckError as e:
        print(f"pericem: bad deck: {e}", file=sys.stderr)
        return 2
    out = _deck_output(a, deck)
    if deck.scenario == "column":
        from dataclasses import asdict

        from .scenarios import column

        try:
            column.spec(deck.material, **deck.column_options())
        except ValueError as e:
            print(f"pericem: bad deck: {e}", file=sys.stderr)
            return 2
        _note_coefficients(deck.neighbours)
        s = _run_column_to(
            out,
            asdict(deck.material),
            deck.column_options(),
            deck.snapshots,
            deck.snapshot_every_cycles,
            deck.cycles,
            fields=deck.vtu,
        )
        print(
            strict_json(
                {k: s[k] for k in ("t_f", "t_F", "criterion", "censored")}
                | _uncalibrated(s["provenance"]["coefficients"])
                | {"directory": str(out.path)},
                indent=1,
            )
        )
        return 0
    from . import coefficients

    _note_coefficients(deck.neighbours)
    res = _run_deck(deck)
    summary = json.loads(json.dumps(res["summary"], default=float)) | _uncalibrated(
        coefficients.provenance(deck.neighbours)
    )
    from .provenance import deck_record

    # the file records what ran (provenance.py); stdout keeps to the results
    recorded = summary | {"provenance": json.loads(json.dumps(deck_record(summary, res["spec"]), default=float))}

    def write(tmp: Path) -> None:
        (tmp / "summary.json").write_text(strict_json(recorded, indent=1))
        if deck.vtu:
            r = res["result"]
            write_vtu(tmp / "state.vtu", r.points, {"u": r.u, "F": r.F, "damage": r.damage, "c": r.c})

    out.write(write, "pericem run")
    print(strict_json(summary, indent=1))
    return 0


def _cmd_converge(a) -> int:
    """A refinement study (`converge.py`): every input checked before the first level
    runs (exit 2); the report to stdout (markdown, or strict JSON with --json) and with
    --out to a folder: convergence.json, convergence.md and convergence.png."""
    from . import converge

    try:
        levels = converge.parse_levels(a.levels) if a.levels else list(converge.DEFAULT_LEVELS[a.sequence])
        material, options = _parse_sets(a.set)
        if material:
            raise ValueError(f"--set {sorted(material)[0]}: converge takes the column's options, not material inputs")
        converge.check_study(a.scenario, a.sequence, levels, options, a.coefficients)
        out = OutputDirectory.checked(a.out, flag="--out", overwrite=a.overwrite) if a.out is not None else None
    except ValueError as e:
        print(_input_error_line(e), file=sys.stderr)
        return 2

    def progress(k, level, values):
        shown = ", ".join(
            f"{q} {v:.6g}" if isinstance(v, float) else f"{q} {v}" for q, v in values.items() if not q.startswith("_")
        )
        print(
            f"pericem: level {k + 1}/{len(levels)} (N = {level[0]}, s = {level[1]:.4g}): {shown}; "
            f"{values['_wall_s']:.1f} s",
            file=sys.stderr,
        )

    study = converge.run(
        a.scenario, a.sequence, levels, progress=progress, options=options, coefficients=a.coefficients
    )
    if out is not None:

        def fill(tmp: Path) -> None:
            (tmp / "convergence.json").write_text(strict_json(study, indent=1) + "\n")
            (tmp / "convergence.md").write_text(converge.table(study) + "\n")
            converge.plot(study, tmp / "convergence.png")

        out.write(fill, "pericem converge")
        print(f"pericem: wrote {out.path}", file=sys.stderr)
    print(strict_json(study["records"], indent=1) if a.json else converge.table(study))
    return 0


def _cmd_reproduce(a) -> int:
    from .reproduce import reproduce

    return reproduce(Path(a.out), quick=a.quick, overwrite=a.overwrite)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pericem", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("verify", help="run verification cases (A1, A2, A3, A6)")
    v.add_argument("cases", nargs="*")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=_cmd_verify)
    c = sub.add_parser("calibrate", help="compute the PD coefficients and write the coefficient file")
    c.add_argument(
        "--file",
        default=None,
        help="coefficient file to write (default: the per-user data folder's, "
        "$PERICEM_DATA_DIR or ~/.local/share/pericem; never the installed package)",
    )
    c.add_argument(
        "--allow-uncalibrated",
        action="store_true",
        help="write the file even if a coefficient could not be calibrated (marked calibrated = false); "
        "without it such a run writes nothing and exits 1",
    )
    c.add_argument(
        "--neighbours",
        type=_lattice_argument("neighbours"),
        default=20,
        help="neighbour count N of every calibration run (the coefficients belong to it; default 20)",
    )
    c.add_argument(
        "--spacing",
        type=_lattice_argument("spacing"),
        default=0.5,
        help="lattice spacing of every calibration run [cm] (default 0.5, the spec's)",
    )
    c.set_defaults(func=_cmd_calibrate)
    r = sub.add_parser("run", help="run an input deck (TOML), or `run column [--set name=value ...] [--json]`")
    r.add_argument("deck", help="a deck file, or the scenario name `column`")
    r.add_argument(
        "--out",
        default=None,
        help="output folder, new or empty (it wins over a deck's [output] "
        "directory); `run column --out DIR` writes summary.json and the field series there",
    )
    r.add_argument("--overwrite", action="store_true", help="replace an earlier pericem output in the output folder")
    r.add_argument(
        "--set", action="append", metavar="NAME=VALUE", help="column: material input (table units) or option"
    )
    r.add_argument(
        "--snapshot",
        action="append",
        type=float,
        metavar="T",
        help="column with --out: also keep the fields at time T [yr]",
    )
    r.add_argument("--cycles", action="store_true", help="column with --out: write the per-cycle table cycles.csv")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=_cmd_run)
    g = sub.add_parser(
        "converge",
        help="a refinement study of one scenario: every QoI per level, its observed order and extrapolated value",
    )
    g.add_argument("scenario", help="column, bending (A4), compression (A5) or diffusion (A7)")
    g.add_argument(
        "--sequence",
        choices=("horizon", "ratio"),
        default="horizon",
        help="horizon: the horizon fixed, N = 20, 44, 80 at s = 1/2, 1/3, 1/4 (default); "
        "ratio: N = 20 fixed, s = 1/2, 1/3, 1/4",
    )
    g.add_argument("--levels", default=None, help="the lattices, coarse to fine, as N:s,N:s,... (e.g. 20:1/2,44:1/3)")
    g.add_argument(
        "--out", default=None, help="also write convergence.json, .md and .png to this folder (new or empty)"
    )
    g.add_argument("--overwrite", action="store_true", help="replace an earlier pericem output there")
    g.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="column: an option at every level (e.g. quadrature=partial_volumes, reaction_trigger=cell); "
        "bending: quadrature",
    )
    g.add_argument(
        "--coefficients",
        choices=("calibrated", "bulk"),
        default="calibrated",
        help="column, bending: each level's calibrated file (default) or the bulk-consistent values (any N)",
    )
    g.add_argument("--json", action="store_true", help="the records as strict JSON")
    g.set_defaults(func=_cmd_converge)
    q = sub.add_parser("reproduce", help="regenerate figures and a report")
    q.add_argument("--quick", action="store_true")
    q.add_argument("--out", default="results", help="output folder, new or empty (default results)")
    q.add_argument("--overwrite", action="store_true", help="replace an earlier pericem output there")
    q.set_defaults(func=_cmd_reproduce)
    from .studies.cli import add_study_subparsers

    st = sub.add_parser("study", help="sensitivity and uncertainty studies (create, run, status, analyze, ...)")
    add_study_subparsers(st.add_subparsers(dest="study_command", required=True))
    return p


def main(argv: list[str] | None = None) -> int:
    """Run one command. Bad input exits 2 with one line; so does a file-system error
    (read-only folder, full disk: `OSError`, the file named). A reader of stdout that
    went away (`| head`) ends the command quietly with 141 (`json_output`)."""
    p = build_parser()
    a = p.parse_args(argv)
    try:
        code = a.func(a)
        sys.stdout.flush()  # a closed pipe shows here, not in Python's exit-time flush
        return code
    except BrokenPipeError:
        return exit_on_closed_stdout()
    except ValueError as e:
        print(_input_error_line(e), file=sys.stderr)
        return 2
    except OSError as e:
        where = f"{e.filename}: " if e.filename is not None else ""
        print(f"pericem: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
