"""``pericem study`` commands that read a study's results: analyze, convergence,
failure, fit, compare, surrogate (S4), export and plot.  They never run the model and never
write the store; the commands that create and run studies are in ``cli.py``. Each
``--json`` output is strict JSON (``json_output.strict_json``: null for a missing or
undefined number), and errors are one line each (``cli._guarded``)."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from ..json_output import strict_json
from .cli_common import UsageError, check_int as _check_int, open_study as _open
from .samplers import sobol_rows
from .study import Study

__all__ = ["add_analysis_subparsers", "SURROGATE_SIZES", "EXPORT_FORMATS"]

EXPORT_FORMATS = ("parquet", "csv")


def _print_analysis(res: dict[str, Any]) -> None:
    import pandas as pd

    with pd.option_context("display.width", 160, "display.max_columns", 30, "display.precision", 4):
        if "local_sensitivities" in res:
            t = pd.DataFrame(res["local_sensitivities"])
            print(
                t[["qoi", "input", "unit", "y_mid", "delta_lower", "delta_upper", "swing", "censored"]].to_string(
                    index=False
                )
            )
        flaw = res.get("model_configuration", {}).get("flaw")
        if flaw is not None:
            print(
                f"column flaw (rule {flaw['selection']}): {flaw['points']} points, {flaw['area']:.4g} cm^2 "
                f"against the nominal half-disk {flaw['nominal_area']:.4g} cm^2"
            )
        for q, e in res.get("sobol", {}).items():
            print(
                f"\n== Sobol' indices of {q} (N = {e['N']}, {e['runs']} runs, "
                f"{int(100 * e['conf_level'])}% bootstrap CI, censored "
                f"{100 * e['censored_fraction']:.2f}%) =="
            )
            t = pd.DataFrame(e["first_order"])
            t["note"] = ["not distinguishable from zero" if z else "" for z in t["S1_not_distinguishable_from_zero"]]
            print(t[["input", "S1", "S1_lo", "S1_hi", "ST", "ST_conf", "note"]].to_string(index=False))
            s2 = pd.DataFrame(e["second_order"])
            if len(s2):
                s2 = s2.reindex(s2["S2"].abs().sort_values(ascending=False).index).head(10)
                print("largest second-order indices:")
                print(s2.to_string(index=False))
            if "censoring_effect" in e:
                ce = e["censoring_effect"]
                print(
                    f"censoring rule t_max vs 2 t_max moves S_i by up to "
                    f"{ce['max_abs_dS1']:.4f}, S_Ti by up to {ce['max_abs_dST']:.4f}"
                )
        if "uncertainty" in res:
            u = res["uncertainty"]
            for name, q in u["quantities"].items():
                ln = q["lognormal"]
                fit = (
                    f"lognormal mu={ln['mu']:.4g} sigma={ln['sigma']:.4g} (KS distance {ln['ks_distance']:.3f})"
                    if ln
                    else "no lognormal fit"
                )
                qs = ", ".join(f"q{k}={v:.4g}" for k, v in q["quantiles"].items())
                print(
                    f"{name}: mean {q['mean']:.4g} std {q['std']:.4g}; {qs}; {fit}; "
                    f"censored {100 * q['censored_fraction']:.2f}%"
                )
                if "uncensored_quantiles" in q:
                    print(
                        "  uncensored runs only: "
                        + ", ".join(f"q{k}={v:.4g}" for k, v in q["uncensored_quantiles"].items())
                    )
            if "criteria" in u:
                print("failure criteria: " + ", ".join(f"{k} {v}" for k, v in u["criteria"].items()))
            if "correlation" in u:
                c = u["correlation"]
                print(
                    f"correlation {c['between'][0]}-{c['between'][1]}: pearson "
                    f"{c['pearson']:.4f}, spearman {c['spearman']:.4f}"
                )
            if "minimum_warning_time" in u:
                w = u["minimum_warning_time"]
                if w["value"] is None:
                    print(
                        f"minimum warning time t_F - t_f: no run both cracked and failed by t_max "
                        f"({w['n_failure_censored']} cracked without failing, {w['n_not_cracked']} "
                        f"did not crack)"
                    )
                else:
                    bound = (
                        "exact: no censored run can be shorter"
                        if w["exact"]
                        else f"a run cracked but not failed by t_max could be as short as {w['lower']:.4g} yr"
                    )
                    print(
                        f"minimum warning time t_F - t_f: {w['value']:.4g} yr (sample {w['sample']}, "
                        f"over the {w['n_observed']} runs that cracked and failed by t_max; {bound}; "
                        f"{w['n_not_cracked']} run(s) did not crack by t_max, no warning time observed)"
                    )
        if "failure_probability" in res:
            fp = res["failure_probability"]
            fmt = lambda v: "> data" if v is None else f"{v:.4g}"  # noqa: E731
            print(
                f"time by which a fraction p of the runs has it, {100 * fp['conf_level']:g} % "
                f"distribution-free intervals (`pericem study failure` for the curves):"
            )
            for q, rows in fp["quantiles"].items():
                print(
                    f"  {q}: "
                    + "; ".join(f"p={r['p']:g} {fmt(r['value'])} [{fmt(r['lo'])}, {fmt(r['hi'])}]" for r in rows)
                )


def cmd_analyze(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError, analyze_study

    study = _open(args.dir)
    if args.n is not None:
        n_max = study.definition.n
        if study.definition.sampler != "sobol":
            raise UsageError("--n", f"only for a Sobol' study (this one is {study.definition.sampler})")
        if not 2 <= args.n <= n_max:
            raise UsageError("--n", f"must be in [2, {n_max}] (got {args.n})")
    try:
        res = analyze_study(study, n=args.n)
    except (FailedSamplesError, IncompleteStudyError) as exc:
        print(f"pericem study analyze: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(strict_json(res, indent=1))
    else:
        _print_analysis(res)
    return 0


def _prefix_arg(study: Any, n: int | None, command: str) -> int | None:
    """A Sobol' study's base-size prefix: ``--n`` (checked) or the largest finished one;
    None (with the reason printed) when nothing has finished yet."""
    if n is not None:
        _check_int("--n", n, 2, study.definition.n)
        return n
    from .analysis import finished_prefix

    m = finished_prefix(study)
    if m is None:
        print(f"pericem study {command}: no finished prefix of {study.path} yet (not even N = 2)", file=sys.stderr)
    return m


def _distribution_prefix_arg(study: Any, n: int | None, command: str) -> int | None:
    """``--n`` for commands over a sample of the inputs' distribution: a Sobol' study's
    prefix (as `_prefix_arg`; 0 when nothing has finished), None for an LHS."""
    if study.definition.sampler == "sobol":
        return _prefix_arg(study, n, command) or 0
    if n is not None:
        raise UsageError("--n", f"only a Sobol' study has prefixes (this one is {study.definition.sampler})")
    return None


def _check_qois(d: Any, qois: Sequence[str] | None) -> None:
    for q in qois or []:
        if q not in d.model_spec.qois:
            raise UsageError("--qoi", f"{q!r} is not an output of model {d.model!r} (one of {list(d.model_spec.qois)})")


def cmd_failure(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError
    from .failure_probability import study_failure_probability, to_json

    study = _open(args.dir)
    d = study.definition
    if d.sampler == "oat":
        raise UsageError("DIR", "a one-at-a-time study is not a sample of the inputs' distribution")
    qois = d.model_spec.qois
    _check_qois(d, args.qoi)
    probs = args.p or [0.01, 0.05, 0.1, 0.5]
    for p_ in probs:
        if not 0.0 < p_ < 1.0:
            raise UsageError("--p", f"{p_!r} out of range; allowed: (0, 1)")
    t_max = d.t_max if d.model_spec.censoring else None
    for t in args.time or []:
        if not (0.0 <= t and (t_max is None or t < t_max)):
            raise UsageError("--time", f"{t!r} out of range; allowed: [0, t_max = {t_max})")
    n = _distribution_prefix_arg(study, args.n, "failure")
    if n == 0:
        return 1
    default = [q for q in ("t_f", "t_F") if q in qois] or list(qois)
    try:
        res = study_failure_probability(study, args.qoi or default, probabilities=probs, n=n, times=args.time or None)
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study failure: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(strict_json(to_json(res), indent=1))
        return 0
    print(
        f"{study.path}: {res['n_runs']} runs, t_max = {res['t_max']}, "
        f"{100 * res['conf_level']:g} % intervals ({res['interval']})"
    )
    fmt = lambda v: "> data" if v is None else f"{v:.4g}"  # noqa: E731
    for q, e in res["qois"].items():
        print(f"\n{q}: censored {100 * e['censored_fraction']:.2f} %")
        print("  time by which a fraction p has it (distribution-free interval):")
        for r in e["quantiles"]:
            print(f"    p = {r['p']:<5g} {fmt(r['value']):>8}  [{fmt(r['lo'])}, {fmt(r['hi'])}] yr")
        c = e["curve"]
        rows = c if args.time else c.iloc[sorted({round(k * (len(c) - 1) / 10) for k in range(11)})]
        print("  P(%s <= t):" % q)
        for _, r in rows.iterrows():
            print(f"    t = {r['t']:<8.4g} P = {r['P']:.4f}  [{r['P_lo']:.4f}, {r['P_hi']:.4f}]")
    return 0


def cmd_fit(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError
    from .power_law import study_power_law

    study = _open(args.dir)
    d = study.definition
    if d.sampler == "oat":
        raise UsageError("DIR", "a one-at-a-time study is not a sample of the inputs' distribution")
    _check_qois(d, [args.qoi])
    if args.input not in study.inputs.names:
        raise UsageError("--input", f"{args.input!r} is not an input of the study (one of {list(study.inputs.names)})")
    _check_int("--resamples", args.resamples, 10, 100_000)
    n = _distribution_prefix_arg(study, args.n, "fit")
    if n == 0:
        return 1
    try:
        r = study_power_law(study, args.qoi, args.input, n=n, num_resamples=args.resamples)
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study fit: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(strict_json(r, indent=1))
        return 0
    print(
        f"{study.path}: {r['qoi']} = {r['prefactor']:.4g} {r['input']}^{r['exponent']:.4f} "
        f"(exponent {100 * r['conf_level']:g} % [{r['exponent_lo']:.4f}, {r['exponent_hi']:.4f}], "
        f"{r['resamples']} bootstrap resamples)"
    )
    print(
        f"  R^2 (log-log) {r['r2']:.4f}, residual sd {r['log_residual_sd']:.3f} in log units; "
        f"{r['n']} runs, {r['censored_excluded']} censored left out; {r['input']} in "
        f"[{r['x_range'][0]:.4g}, {r['x_range'][1]:.4g}]"
    )
    return 0


def _print_comparison(r: dict[str, Any]) -> None:
    import numpy as np

    print(f"{r['b']} (B) against {r['a']} (A): {r['shared_rows']} shared sample rows, {r['done_in_both']} done in both")
    if r["model_a"] != r["model_b"]:
        print(f"  models: {r['model_a']} -> {r['model_b']}")
    for key, (va, vb) in r["options_differ"].items():
        print(f"  option {key}: {json.dumps(va)} -> {json.dumps(vb)}")
    if r["code_a"] != r["code_b"]:
        print(f"  code at creation: {str(r['code_a'])[:10]} -> {str(r['code_b'])[:10]}")
    for q, e in r["qois"].items():
        print(
            f"\n{q}: {e['uncensored_in_both']} uncensored in both (censored in A only "
            f"{e['censored_in_a_only']}, in B only {e['censored_in_b_only']}, in both "
            f"{e['censored_in_both']})"
        )
        if not e["uncensored_in_both"]:
            continue
        print(
            f"  changed in {e['changed']} ({100 * e['fraction_changed']:.1f} %): B lower in "
            f"{e['b_lower']}, higher in {e['b_higher']} (sign test p = {e['sign_test_p']:.3g})"
        )
        if "ratio" in e:
            lr, ra = e["log_ratio"], e["ratio"]
            print(
                f"  B/A: median {ra['q50']:.4g}, 5-95 % {ra['q05']:.4g} ... {ra['q95']:.4g}; "
                f"mean log(B/A) {lr['mean']:+.4f} +- {lr['half_width_95']:.4f} (95 %), "
                f"sd {lr['sd']:.4f}"
            )
        d = e["difference"]
        print(
            f"  B - A: median {d['q50']:+.4g}, 5-95 % {d['q05']:+.4g} ... {d['q95']:+.4g}, "
            f"mean {d['mean']:+.4g}; medians {e['median_a']:.4g} -> {e['median_b']:.4g}"
        )
        dep = [t for t in e.get("change_vs_inputs", [])[:3] if np.isfinite(t["eta2"])]
        if dep and e["changed"]:
            what = "log(B/A)" if "ratio" in e else "B - A"
            print(
                f"  {what} depends most on: "
                + ", ".join(f"{t['input']} (eta^2 {t['eta2']:.3f}, rho {t['spearman']:+.3f})" for t in dep)
            )
    for name, e in r["labels"].items():
        print(f"\n{name}: the same in {e['same']} of {r['done_in_both']} rows ({100 * e['fraction_same']:.1f} %)")


def cmd_compare(args: argparse.Namespace) -> int:
    from .paired import aligned_frames, paired_comparison

    a, b = _open(args.a), _open(args.b)
    if args.n is not None:
        _check_int("--n", args.n, 1, 10**9)
    if args.plot:
        _check_out(args.plot, args.overwrite, flag="--plot")
    try:
        frames = aligned_frames(a, b, args.n)
        r = paired_comparison(a, b, qois=args.qoi, frames=frames)
    except ValueError as exc:
        print(f"pericem study compare: {exc}", file=sys.stderr)
        return 1
    if not r["done_in_both"]:
        print(f"pericem study compare: no row is done in both {a.path} and {b.path}", file=sys.stderr)
        return 1
    sobol = []
    if args.sobol:
        from .paired import paired_index_differences

        _check_int("--resamples", args.resamples, 10, 100_000)
        try:
            sobol = [
                paired_index_differences(
                    a, b, q, n=args.sobol_n, transform="log" if args.log else "none", resamples=args.resamples
                )
                for q in (args.qoi or list(r["qois"]))
            ]
        except ValueError as exc:
            print(f"pericem study compare: {exc}", file=sys.stderr)
            return 1
        r["sobol_differences"] = sobol
    if args.plot:
        from ..provenance import figure_subject, study_output_record
        from .figures import paired
        from .paired import paired_panels

        with figure_subject({"studies": {"A": study_output_record(a), "B": study_output_record(b)}}):
            out = paired(paired_panels(a, b, qois=args.qoi, frames=frames), args.plot)
    if args.json:
        print(strict_json(r, indent=1))
    else:
        _print_comparison(r)
        for e in sobol:
            print(
                f"\nSobol' indices of {e['qoi']}, B - A on the first N = {e['N']} base "
                f"points ({e['runs']} rows; paired bootstrap, {e['resamples']} resamples, "
                f"{100 * e['conf_level']:g} %):"
            )
            for t in e["inputs"]:
                print(
                    f"  {t['input']:<10} S_T {t['ST_a']:.4f} -> {t['ST_b']:.4f}  "
                    f"d {t['dST']:+.4f} [{t['dST_lo']:+.4f}, {t['dST_hi']:+.4f}]   "
                    f"S_1 {t['S1_a']:.4f} -> {t['S1_b']:.4f}  d {t['dS1']:+.4f} "
                    f"[{t['dS1_lo']:+.4f}, {t['dS1_hi']:+.4f}]"
                )
        if args.plot:
            print(f"\nwrote {out}")
    return 0


def cmd_convergence(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError, sobol_convergence

    study = _open(args.dir)
    d = study.definition
    if d.sampler != "sobol":
        raise UsageError("DIR", f"only a Sobol' study has prefixes (this one is {d.sampler})")
    qois = d.model_spec.qois
    _check_qois(d, args.qoi)
    names = list(study.inputs.names)
    for x in args.input or []:
        if x not in names:
            raise UsageError("--input", f"{x!r} is not an input of the study (one of {names})")
    _check_int("--resamples", args.resamples, 10, 100_000)
    n = _prefix_arg(study, args.n, "convergence")
    if n is None:
        return 1
    _check_int("--n-min", args.n_min, 2, n)
    transform = "log" if args.log else "none"
    try:
        tables = [
            sobol_convergence(study, q, n_min=args.n_min, num_resamples=args.resamples, n=n, transform=transform)
            for q in (args.qoi or qois)
        ]
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study convergence: {exc}", file=sys.stderr)
        return 1
    import pandas as pd

    t = pd.concat(tables, ignore_index=True)
    if args.input:
        t = t[t["input"].isin(args.input)]
    if args.json:
        print(
            strict_json(
                {
                    "study": str(study.path),
                    "n": n,
                    "resamples": args.resamples,
                    "bootstrap_seed": int(d.seed or 0) + 1,
                    "rows": t.to_dict(orient="records"),
                },
                indent=1,
            )
        )
        return 0
    print(
        f"{study.path}: Sobol' indices on the prefixes N = {args.n_min} ... {n} of one "
        f"design ({'log ' if args.log else ''}QoIs; 95 % bootstrap half-widths, "
        f"{args.resamples} resamples)"
    )
    for (q, x), g in t.groupby(["qoi", "input"], sort=False):
        print(f"\n{q}, {x}:")
        for r in g.itertuples():
            print(
                f"  N {r.N:>6} ({r.runs:>7} runs, censored {100 * r.censored_fraction:5.2f} %)"
                f"  S_T {r.ST:+.3f} +- {r.ST_conf:.3f}   S_1 {r.S1:+.3f} +- {r.S1_conf:.3f}"
            )
    return 0


#: S4's default training sizes (runs): the sizes of the tables in docs/S4_SURROGATE.md.
SURROGATE_SIZES = (32, 48, 64, 96, 128, 192, 256, 512, 1024, 2048, 4096, 8192)


def cmd_surrogate(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError
    from .surrogate import study_runs_needed

    study = _open(args.dir)
    d = study.definition
    if d.sampler != "sobol":
        raise UsageError(
            "DIR",
            f"S4 compares against Monte-Carlo Sobol' indices, so it needs a Sobol' study (this one is {d.sampler})",
        )
    _check_qois(d, [args.qoi])
    _check_int("--resamples", args.resamples, 10, 100_000)
    if not 0.0 < args.tol < 1.0:
        raise UsageError("--tol", f"{args.tol!r} out of range; allowed: (0, 1)")
    if not 0.0 < args.holdout < 1.0:
        raise UsageError("--holdout", f"{args.holdout!r} out of range; allowed: (0, 1)")
    qs = args.q or [0.5]
    for q in qs:
        if not 0.0 < q <= 1.0:
            raise UsageError("--q", f"{q!r} out of range; allowed: (0, 1]")
    n = _prefix_arg(study, args.n, "surrogate")
    if n is None:
        return 1
    n_test = int(round(args.holdout * n))
    if not 1 <= n_test < n:
        raise UsageError("--holdout", f"{args.holdout} of N = {n} base points leaves no training or no test base point")
    pool = (n - n_test) * sobol_rows(1, len(study.inputs))
    transform = "log" if args.log else None
    t0 = time.perf_counter()
    if args.split is not None:
        if args.size:
            raise UsageError("--size", "not with --split (which fits one PCE, of --split runs)")
        if not 2 <= args.split <= pool:
            raise UsageError(
                "--split", f"{args.split} out of range; allowed: [2, {pool}] (the training pool of N = {n})"
            )
        return _surrogate_split(study, args, n, qs, transform, t0)
    sizes = sorted(set(args.size)) if args.size else [s for s in SURROGATE_SIZES if s <= pool]
    for s in sizes:
        if not 2 <= s <= pool:
            raise UsageError(
                "--size",
                f"{s} out of range; allowed: [2, {pool}] (the training pool of N = {n} with holdout {args.holdout:g})",
            )
    try:
        r = study_runs_needed(
            study,
            args.qoi,
            transform=transform,
            q=qs,
            tol=args.tol,
            sizes=sizes,
            holdout=args.holdout,
            n=n,
            num_resamples=args.resamples,
        )
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study surrogate: {exc}", file=sys.stderr)
        return 1
    label = f"log {args.qoi}" if args.log else args.qoi
    if args.json:
        out = {
            "study": str(study.path),
            "qoi": label,
            "n": n,
            "reference_runs": sobol_rows(n, len(study.inputs)),
            "holdout": args.holdout,
            "q": qs,
            "resamples": args.resamples,
            "seconds": time.perf_counter() - t0,
            **r.to_json(),
        }
        print(strict_json(out, indent=1))
        return 0
    ref_runs = sobol_rows(n, len(study.inputs))
    print(
        f"{study.path}: PCE of {label} against the Monte-Carlo indices of N = {n} "
        f"({ref_runs} runs; 95 % bootstrap half-widths, {args.resamples} resamples); "
        f"trained on growing prefixes of {pool} runs, validated on the other {ref_runs - pool}"
    )
    print("\nreference:")
    for x in r.reference.itertuples():
        print(f"  {x.input:>9}  S_1 {x.S1:+.4f} +- {x.S1_conf:.4f}   S_T {x.ST:+.4f} +- {x.ST_conf:.4f}")
    print(
        f"\n{'runs':>6} {'p':>3} {'q':>4} {'terms':>5} {'r2 test':>8} "
        f"{'max err S_1':>18} {'max err S_T':>18}  within {args.tol:g}"
    )
    for x in r.table.itertuples():
        print(
            f"{x.n:>6} {x.degree:>3} {x.q:>4g} {x.terms:>5} {x.test_r2:>8.4f} "
            f"{x.max_err_S1:>8.4f} ({x.worst_S1:>7}) {x.max_err_ST:>8.4f} ({x.worst_ST:>7})  "
            f"{'yes' if x.within_tol else 'no'}"
        )
    fmt = lambda v: "none of the sizes" if v is None else f"{v} runs"  # noqa: E731
    print(
        f"\nfirst within +-{args.tol:g}: {fmt(r.n_first)}; within at every larger size "
        f"tried: {fmt(r.n_stable)} ({time.perf_counter() - t0:.0f} s)"
    )
    return 0


def _surrogate_split(
    study: Study, args: argparse.Namespace, n: int, qs: list[float], transform: str | None, t0: float
) -> int:
    """``surrogate --split RUNS``: each Monte-Carlo S_T split into what the PCE of RUNS
    runs holds and what it does not (python/pericem/studies/surrogate_gap.py)."""
    from .analysis import FailedSamplesError, IncompleteStudyError
    from .surrogate_gap import surrogate_gap

    try:
        frame, summary = surrogate_gap(
            study, args.qoi, transform=transform, q=qs, size=args.split, holdout=args.holdout, n=n
        )
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study surrogate: {exc}", file=sys.stderr)
        return 1
    summary["seconds"] = time.perf_counter() - t0
    if args.json:
        print(strict_json({"study": str(study.path), **summary, "by_input": frame.to_dict(orient="records")}, indent=1))
        return 0
    print(
        f"{study.path}: Jansen S_T of {summary['qoi']} on the {summary['runs']} runs of "
        f"N = {n}, split against a PCE of {args.split} runs (degree {summary['degree']}, "
        f"q = {summary['q']:g}, {summary['terms']} terms):"
    )
    print("  S_T(model) = S_T(PCE on the same rows) + cross + residual; gap = S_T(model) - S_T(PCE, analytic)")
    print(
        f"\n{'input':>9} {'S_T model':>10} {'PCE exact':>10} {'PCE on rows':>12} "
        f"{'cross':>9} {'residual':>9} {'gap':>9} {'changed':>8}"
    )
    for x in frame.itertuples():
        print(
            f"{x.input:>9} {x.ST_mc:>10.5f} {x.ST_pce:>10.5f} {x.ST_mc_of_pce:>12.5f} "
            f"{x.cross:>9.5f} {x.residual:>9.5f} {x.gap:>+9.5f} {x.changed:>8.3f}"
        )
    print("  (changed: the fraction of base points where changing the input changes the run's result at all)")
    print(
        f"\nresidual variance / variance of the QoI: {summary['residual_var_train']:.5f} on "
        f"the training runs, {summary['residual_var_other']:.5f} on the others; "
        f"sum of S_T: model {summary['sum_ST_mc']:.4f}, PCE {summary['sum_ST_pce']:.4f} "
        f"({summary['seconds']:.0f} s)"
    )
    return 0


def _check_out(out: str, overwrite: bool, flag: str = "--out", sidecar: bool = False) -> Path:
    """The file a command writes, checked before any work: not a folder, in a folder
    that exists, and not an existing file (nor, with `sidecar`, its provenance
    sidecar) unless `--overwrite` is given: pericem never replaces a file unasked."""
    p = Path(out)
    if p.is_dir():
        raise UsageError(flag, f"{out} is a directory; give a file name")
    if not p.parent.exists() and str(p.parent) != "":
        raise UsageError(flag, f"directory {p.parent} does not exist")
    if not overwrite:
        from ..provenance import sidecar_path

        for f in (p, sidecar_path(p)) if sidecar else (p,):
            if f.exists() or f.is_symlink():
                raise UsageError(flag, f"{f} exists; pericem replaces a file only with --overwrite")
    return p


def cmd_export(args: argparse.Namespace) -> int:
    study = _open(args.dir)
    out = _check_out(args.out, args.overwrite, sidecar=True)
    from ..provenance import study_output_record

    with study.store_readonly() as st:
        st.export(out, args.format, provenance=study_output_record(study))
    print(f"wrote {out}")
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from .analysis import FailedSamplesError, IncompleteStudyError
    from .figures import FIGURE_KINDS, LOG_AXES_KINDS, plot_study

    study = _open(args.dir)
    out = _check_out(args.out, args.overwrite)
    need = FIGURE_KINDS[args.kind][0]
    need = need if isinstance(need, tuple) else (need,)
    sampler = study.definition.sampler
    if sampler not in need:
        raise UsageError("KIND", f"{args.kind} needs a {' or '.join(need)} study (this one is {sampler})")
    if sampler != "sobol" and args.n is not None:
        raise UsageError("--n", f"only for the Sobol' figures, not {args.kind}")
    if sampler != "sobol" and args.log and args.kind not in LOG_AXES_KINDS:
        raise UsageError("--log", f"for the Sobol' figures and {', '.join(LOG_AXES_KINDS)} only, not {args.kind}")
    if args.kind == "failure-probability" and args.log:
        raise UsageError("--log", "not for the failure-probability figure")
    if args.n is not None:
        _check_int("--n", args.n, 2, study.definition.n)
    try:
        plot_study(study, args.kind, out, n=args.n, transform="log" if args.log else "none")
    except (FailedSamplesError, IncompleteStudyError, ValueError) as exc:
        print(f"pericem study plot: {exc}", file=sys.stderr)
        return 1
    print(f"wrote {out}")
    return 0


def add_analysis_subparsers(add: Callable[[str, Callable[[argparse.Namespace], int], str], Any]) -> None:
    """Add analyze/convergence/failure/fit/compare/surrogate/export/plot through ``add(name, fn,
    help)`` (``cli.add_study_subparsers``'s adder: it wraps ``fn`` for exit codes)."""
    from .figures import FIGURE_KINDS

    p = add("analyze", cmd_analyze, "analysis for the study's sampler (S1, S2 or S3)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--json", action="store_true")
    p.add_argument(
        "--n",
        type=int,
        default=None,
        metavar="N",
        help="Sobol' study: analyse the first N base points only (a finished prefix while the rest runs)",
    )

    p = add(
        "convergence",
        cmd_convergence,
        "Sobol' indices on the prefixes N = n_min, 2 n_min, ... of one design (no new runs)",
    )
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--qoi", action="append", metavar="NAME", help="QoI (repeatable; default: every QoI of the model)")
    p.add_argument(
        "--input", action="append", metavar="NAME", help="print only these inputs' indices (repeatable; default: all)"
    )
    p.add_argument("--log", action="store_true", help="analyse log(QoI) (positive QoIs)")
    p.add_argument("--n", type=int, default=None, help="largest prefix (default: the largest finished N / 2^k)")
    p.add_argument("--n-min", type=int, default=16, help="smallest prefix (default 16)")
    p.add_argument("--resamples", type=int, default=200, help="bootstrap resamples per index (default 200)")
    p.add_argument("--json", action="store_true")

    p = add(
        "failure", cmd_failure, "probability of cracking / failure by time t and service-life quantiles (LHS or Sobol')"
    )
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--qoi", action="append", metavar="NAME", help="QoI (repeatable; default t_f and t_F)")
    p.add_argument("--time", action="append", type=float, metavar="T", help="evaluate at T [yr] (repeatable)")
    p.add_argument(
        "--p", action="append", type=float, metavar="P", help="quantile level (repeatable; default 0.01 0.05 0.1 0.5)"
    )
    p.add_argument("--n", type=int, default=None, help="Sobol' study: base-size prefix (default: the largest finished)")
    p.add_argument("--json", action="store_true")

    p = add("fit", cmd_fit, "a QoI against one input as a power law q = a x^b (log-log least squares)")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--qoi", required=True, metavar="NAME")
    p.add_argument("--input", required=True, metavar="NAME")
    p.add_argument("--n", type=int, default=None, help="Sobol' study: base-size prefix (default: the largest finished)")
    p.add_argument("--resamples", type=int, default=200, help="bootstrap resamples for the exponent (default 200)")
    p.add_argument("--json", action="store_true")

    p = add(
        "compare",
        cmd_compare,
        "row-by-row comparison of study B against study A on the sample rows they share "
        "(a model variant on the same design; no new runs)",
    )
    p.add_argument("a", metavar="A")
    p.add_argument("b", metavar="B")
    p.add_argument("--qoi", action="append", metavar="NAME", help="QoI (repeatable; default: the QoIs of both models)")
    p.add_argument("--n", type=int, default=None, metavar="ROWS", help="compare the first ROWS shared rows only")
    p.add_argument(
        "--sobol",
        action="store_true",
        help="also B - A of every S_1 and S_T (two Sobol' studies), with a paired "
        "bootstrap over the shared base points",
    )
    p.add_argument(
        "--sobol-n",
        type=int,
        default=None,
        metavar="N",
        help="with --sobol: base size (default: the largest in the shared rows)",
    )
    p.add_argument("--log", action="store_true", help="with --sobol: indices of log(QoI)")
    p.add_argument("--resamples", type=int, default=1000, help="with --sobol: bootstrap resamples (default 1000)")
    p.add_argument(
        "--plot",
        metavar="FILE",
        default=None,
        help="also write a PNG: B against A, and the change against the input it depends on most, per QoI",
    )
    p.add_argument("--overwrite", action="store_true", help="with --plot: replace an existing FILE")
    p.add_argument("--json", action="store_true")

    p = add(
        "surrogate",
        cmd_surrogate,
        "S4: runs a polynomial-chaos surrogate needs for its Sobol' indices to match the "
        "study's Monte-Carlo ones (Sobol' study; no new runs)",
    )
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--qoi", required=True, metavar="NAME")
    p.add_argument("--log", action="store_true", help="fit log(QoI) and compare with the indices of log(QoI)")
    p.add_argument("--n", type=int, default=None, help="reference: base-size prefix (default: the largest finished)")
    p.add_argument(
        "--size",
        action="append",
        type=int,
        metavar="RUNS",
        help="training size (repeatable; default: " + ", ".join(map(str, SURROGATE_SIZES)) + ", up to the pool)",
    )
    p.add_argument(
        "--q",
        action="append",
        type=float,
        metavar="Q",
        help="hyperbolic truncation (repeatable, the best by LOO error is kept; default 0.5; 1 is total degree)",
    )
    p.add_argument(
        "--split",
        type=int,
        metavar="RUNS",
        default=None,
        help="instead of the runs-needed table: split every Monte-Carlo S_T into "
        "what the PCE of RUNS runs holds, the estimator's error and the "
        "residual the PCE cannot hold",
    )
    p.add_argument("--tol", type=float, default=0.02, help="tolerance on every S_1 and S_T (default 0.02)")
    p.add_argument(
        "--holdout", type=float, default=0.25, help="fraction of the base points held out for validation (default 0.25)"
    )
    p.add_argument("--resamples", type=int, default=200, help="bootstrap resamples of the reference (default 200)")
    p.add_argument("--json", action="store_true")

    p = add("export", cmd_export, "export all samples and results")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--format", choices=EXPORT_FORMATS, required=True)
    p.add_argument("--out", required=True, metavar="FILE")
    p.add_argument("--overwrite", action="store_true", help="replace an existing FILE (and its provenance sidecar)")

    p = add("plot", cmd_plot, "write a figure of the study as PNG")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("kind", metavar="KIND", choices=list(FIGURE_KINDS), help="one of: " + ", ".join(FIGURE_KINDS))
    p.add_argument("--out", required=True, metavar="FILE")
    p.add_argument("--overwrite", action="store_true", help="replace an existing FILE")
    p.add_argument(
        "--n", type=int, default=None, help="Sobol' figures: base-size prefix (default: the largest finished)"
    )
    p.add_argument(
        "--log", action="store_true", help="Sobol' figures: indices of log(QoI); joint, histograms: log axes"
    )
