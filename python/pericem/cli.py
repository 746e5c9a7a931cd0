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

    rec = calibrate.run(a.file)
    print(json.dumps(rec, indent=1))
    return 0


def _run_deck(deck) -> dict:
    from . import coefficients
    from .scenarios import bending, shrinkage_cylinder, tension

    coeffs = coefficients.values()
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
    """--set name=value for the column: material inputs (table units) or options."""
    from .deck import MATERIAL_FIELDS, DeckError
    from .scenarios.column import DEFAULTS

    material, options = {}, {}
    for item in pairs or []:
        if "=" not in item:
            raise DeckError(f"--set {item!r}: expected name=value")
        name, raw = item.split("=", 1)
        if name in MATERIAL_FIELDS:
            try:
                material[name] = MATERIAL_FIELDS[name].check(f"--set {name}", float(raw))
            except ValueError as e:
                raise DeckError(str(e) if isinstance(e, DeckError) else f"--set {name}: {raw!r} is not a number") from None
        elif name in DEFAULTS:
            d = DEFAULTS[name]
            if isinstance(d, bool):
                if raw.lower() not in ("true", "false"):
                    raise DeckError(f"--set {name}: expected true or false, got {raw!r}")
                options[name] = raw.lower() == "true"
            else:
                try:
                    options[name] = type(d)(raw)
                except ValueError:
                    raise DeckError(f"--set {name}: expected {type(d).__name__}, got {raw!r}") from None
        else:
            raise DeckError(f"--set {name}: unknown; allowed: {', '.join(sorted(MATERIAL_FIELDS) + sorted(DEFAULTS))}")
    return material, options


def _cmd_run_column(a) -> int:
    from .deck import DeckError
    from .materials import NOMINAL
    from .scenarios import column

    try:
        material, options = _parse_sets(a.set)
        spec_check = column.spec(NOMINAL.with_(**material), **options)  # validates options
    except (DeckError, ValueError) as e:
        print(f"pericem: invalid input: {e}", file=sys.stderr)
        return 2
    del spec_check
    r = column.run(NOMINAL.with_(**material), **options)
    mode = None
    if r.failure_mode is not None:  # the soft mode at failure, without its shape
        mode = {k: (list(v) if isinstance(v, tuple) else v) for k, v in r.failure_mode.items() if k != "shape"}
    out = {"t_f": r.t_f, "t_F": r.t_F, "criterion": r.criterion, "censored": r.censored,
           "preload_broken": r.preload_broken, "failure_mode": mode, **r.stats}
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
    if a.set:
        print("pericem: invalid input: --set applies to `pericem run column` only", file=sys.stderr)
        return 2
    try:
        deck = load(a.deck)
    except DeckError as e:
        print(f"pericem: bad deck: {e}", file=sys.stderr)
        return 2
    out = deck.output_directory or Path(a.out or "out") / deck.scenario
    res = _run_deck(deck)
    summary = json.loads(json.dumps(res["summary"], default=float))
    # write into a temporary sibling, then move into place: no partial output
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=".pericem-"))
    try:
        (tmp / "summary.json").write_text(json.dumps(summary, indent=1))
        if deck.vtu:
            r = res["result"]
            write_vtu(tmp / "state.vtu", r.points, {"u": r.u, "F": r.F, "damage": r.damage, "c": r.c})
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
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
    c.set_defaults(func=_cmd_calibrate)
    r = sub.add_parser("run", help="run an input deck (TOML), or `run column [--set name=value ...] [--json]`")
    r.add_argument("deck", help="a deck file, or the scenario name `column`")
    r.add_argument("--out", default=None)
    r.add_argument("--set", action="append", metavar="NAME=VALUE", help="column: material input (table units) or option")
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
        print(f"pericem: invalid input: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
