"""The `pericem` command line. Exit codes: 0 success, 1 a verification check failed or a
run failed numerically, 2 bad input (message names the field and allowed range; no
output is written)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

from .file_modes import as_if_created


def _cmd_verify(a) -> int:
    from . import verify

    recs = verify.run(a.cases or None)
    if a.json:
        print(json.dumps([r.as_dict() for r in recs], indent=1))
    else:
        print(verify.table(recs))
    return 0 if all(r.passed is not False for r in recs) else 1


def _cmd_calibrate(a) -> int:
    from . import calibrate

    rec = calibrate.run(a.file, neighbours=a.neighbours, spacing=a.spacing)
    print(json.dumps(rec, indent=1))
    return 0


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
        r = bending.run(deck.spacing, deck.neighbours, coefficients=coeffs, penalty_beta=deck.solver.get("penalty_beta", 1e3))
        summary = {k: r[k] for k in ("spacing", "force", "deflection", "slope", "slope_timoshenko", "slope_bending_only")}
    elif deck.scenario == "tension":
        r = tension.run(deck.spacing, deck.neighbours, penalty_beta=deck.solver.get("penalty_beta", 1e3), coefficients=coeffs)
        summary = {k: r[k] for k in ("E_interior", "nu_interior", "E_from_reaction")} | {"lattice": r["lattice"]}
    else:
        r = shrinkage_cylinder.run(deck.spacing, deck.neighbours, alpha=deck.material.d_alpha or 0.002, coefficients=coeffs)
        summary = {k: r[k] for k in ("r_i", "h", "max_rel_error")}
    return {"summary": summary, "result": r["result"]}


def _parse_sets(pairs: list[str]) -> tuple[dict, dict]:
    """--set name=value for the column: material inputs (table units) or options, each
    checked against the deck's field (type and allowed range)."""
    from .deck import COLUMN_FIELDS, LATTICE_FIELDS, MATERIAL_FIELDS, DeckError

    option_fields = {**LATTICE_FIELDS, **COLUMN_FIELDS}
    material, options = {}, {}
    for item in pairs or []:
        if "=" not in item:
            raise DeckError(f"--set {item!r}: expected name=value")
        name, raw = item.split("=", 1)
        field = MATERIAL_FIELDS.get(name) or option_fields.get(name)
        if field is None:
            raise DeckError(f"--set {name}: unknown; allowed: {', '.join(sorted(MATERIAL_FIELDS) + sorted(option_fields))}")
        if field.kind is bool:
            if raw.lower() not in ("true", "false"):
                raise DeckError(f"--set {name}: expected true or false, got {raw!r}")
            value = raw.lower() == "true"
        else:
            try:
                value = field.kind(raw)
            except ValueError:
                raise DeckError(f"--set {name}: expected {field.kind.__name__}, got {raw!r}") from None
        value = field.check(f"--set {name}", value)
        (material if name in MATERIAL_FIELDS else options)[name] = value
    return material, options


def _input_error_line(e: Exception) -> str:
    """One line for bad input; the core's own messages already begin 'invalid input'."""
    msg = str(e)
    return f"pericem: {msg}" if msg.startswith("invalid input") else f"pericem: invalid input: {msg}"


def _write_directory(out: Path, write) -> None:
    """Call `write(tmp)` on a temporary sibling of `out`, then move it into place: a
    failed or interrupted run leaves no partial output (and an old `out` untouched)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=".pericem-"))
    try:
        as_if_created(tmp, directory=True)
        write(tmp)
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)


def _run_column_to(out: Path | None, material: dict, options: dict, snapshots=(), every=None,
                   cycles: bool = False, fields: bool = True) -> dict:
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
    box = {}
    _write_directory(out, lambda tmp: box.update(column_output.write_run(tmp, sp, m, options, r, cycles=cycles)))
    return box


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
    except (DeckError, ValueError) as e:
        print(_input_error_line(e), file=sys.stderr)
        return 2
    s = _run_column_to(Path(a.out) if a.out else None, material, options, sorted(snaps), cycles=a.cycles)
    out = {"t_f": s["t_f"], "t_F": s["t_F"], "criterion": s["criterion"], "censored": s["censored"],
           "preload_broken": s["preload_broken"], "failure_mode": s["failure_mode"],
           "flaw_points": s["flaw"]["points"], "flaw_area": s["flaw"]["area"], **s["stats"]}
    if a.json:
        print(json.dumps(out))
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
        print("pericem: invalid input: --set, --snapshot and --cycles apply to `pericem run column` only "
              "(in a deck: [material], [column] and [output])", file=sys.stderr)
        return 2
    try:
        deck = load(a.deck)
    except DeckError as e:
        print(f"pericem: bad deck: {e}", file=sys.stderr)
        return 2
    out = deck.output_directory or Path(a.out or "out") / deck.scenario
    if deck.scenario == "column":
        from dataclasses import asdict

        from .scenarios import column

        try:
            column.spec(deck.material, **deck.column_options())
        except ValueError as e:
            print(f"pericem: bad deck: {e}", file=sys.stderr)
            return 2
        s = _run_column_to(out, asdict(deck.material), deck.column_options(), deck.snapshots,
                           deck.snapshot_every_cycles, deck.cycles, fields=deck.vtu)
        print(json.dumps({k: s[k] for k in ("t_f", "t_F", "criterion", "censored")} | {"directory": str(out)}, indent=1))
        return 0
    res = _run_deck(deck)
    summary = json.loads(json.dumps(res["summary"], default=float))

    def write(tmp: Path) -> None:
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1))
        if deck.vtu:
            r = res["result"]
            write_vtu(tmp / "state.vtu", r.points, {"u": r.u, "F": r.F, "damage": r.damage, "c": r.c})

    _write_directory(out, write)
    print(json.dumps(summary, indent=1))
    return 0


def _cmd_reproduce(a) -> int:
    from .reproduce import reproduce

    return reproduce(Path(a.out), quick=a.quick)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="pericem", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    v = sub.add_parser("verify", help="run verification cases (A1, A2, A3, A6)")
    v.add_argument("cases", nargs="*")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=_cmd_verify)
    c = sub.add_parser("calibrate", help="compute the PD coefficients and write the coefficient file")
    c.add_argument("--file", default=None, help="coefficient file (default: the packaged one)")
    c.add_argument("--neighbours", type=_lattice_argument("neighbours"), default=20,
                   help="neighbour count N of every calibration run (the coefficients belong to it; default 20)")
    c.add_argument("--spacing", type=_lattice_argument("spacing"), default=0.5,
                   help="lattice spacing of every calibration run [cm] (default 0.5, the spec's)")
    c.set_defaults(func=_cmd_calibrate)
    r = sub.add_parser("run", help="run an input deck (TOML), or `run column [--set name=value ...] [--json]`")
    r.add_argument("deck", help="a deck file, or the scenario name `column`")
    r.add_argument("--out", default=None, help="output directory (a deck's [output] directory wins); "
                   "`run column --out DIR` writes summary.json and the field series there")
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="column: material input (table units) or option")
    r.add_argument("--snapshot", action="append", type=float, metavar="T", help="column with --out: also keep the fields at time T [yr]")
    r.add_argument("--cycles", action="store_true", help="column with --out: write the per-cycle table cycles.csv")
    r.add_argument("--json", action="store_true")
    r.set_defaults(func=_cmd_run)
    q = sub.add_parser("reproduce", help="regenerate figures and a report")
    q.add_argument("--quick", action="store_true")
    q.add_argument("--out", default="results")
    q.set_defaults(func=_cmd_reproduce)
    from .studies.cli import add_study_subparsers

    st = sub.add_parser("study", help="sensitivity and uncertainty studies (create, run, status, analyze, ...)")
    add_study_subparsers(st.add_subparsers(dest="study_command", required=True))
    return p


def main(argv: list[str] | None = None) -> int:
    p = build_parser()
    a = p.parse_args(argv)
    try:
        return a.func(a)
    except ValueError as e:
        print(_input_error_line(e), file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
