"""Figures of the studies (matplotlib, Agg backend, one PNG per function).

Every function takes analysis results (tables/arrays), writes ``out`` and returns its
path, so figures can be regenerated from a finished study without rerunning anything;
:func:`plot_study` maps a figure kind to the analysis it needs (``pericem study plot``).

Decisions: figures are ``matplotlib.figure.Figure`` objects rendered by the Agg canvas
directly (no ``pyplot``, no ``matplotlib.use``), so no global backend state is touched and
no display is needed; files are written to a temporary name and renamed, so a failed plot
leaves no partial PNG.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from ..provenance import savefig

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "FIGURE_KINDS",
    "tornado",
    "sobol_bars",
    "s2_heatmap",
    "joint",
    "histograms",
    "convergence",
    "failure_probability",
    "paired",
    "plot_study",
]


def _figure(**kwargs: Any) -> "Figure":
    """A new Agg-backed figure (matplotlib is imported here, on first plot, not on import
    of this module: the CLI lists the figure kinds without paying for matplotlib)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: "Figure", out: str | os.PathLike[str]) -> Path:
    out = Path(out)
    tmp = out.with_name(f".{out.stem}.tmp-{os.getpid()}.png")
    try:
        savefig(fig, tmp, dpi=120, bbox_inches="tight", format="png")
        os.replace(tmp, out)
    finally:
        if tmp.exists():
            tmp.unlink()
    return out


def tornado(local: pd.DataFrame, out: str | os.PathLike[str]) -> Path:
    """S1 tornado: change of each QoI [yr] at each input's lower/upper bound."""
    qois = list(dict.fromkeys(local["qoi"]))
    fig = _figure(figsize=(6 * len(qois), 0.4 * local["input"].nunique() + 1.5), layout="constrained")
    for k, q in enumerate(qois):
        ax = fig.add_subplot(1, len(qois), k + 1)
        t = local[local["qoi"] == q].iloc[::-1]  # largest swing on top
        ypos = np.arange(len(t))
        ax.barh(ypos, t["delta_lower"], color="tab:blue", label="input at lower bound")
        ax.barh(ypos, t["delta_upper"], color="tab:red", label="input at upper bound")
        ax.set_yticks(ypos, t["input"])
        ax.axvline(0, color="k", lw=0.8)
        ax.set_xlabel(f"change of {q} from all-mid-point run")
        ax.set_title(f"{q}: mid-point value {t['y_mid'].iloc[0]:.4g}")
        ax.legend(loc="lower right", fontsize=8)
    return _save(fig, out)


def sobol_bars(results: Mapping[str, Any], out: str | os.PathLike[str]) -> Path:
    """Bars of S_i and S_Ti with CI error bars, one panel per QoI.

    ``results`` maps QoI -> :class:`~pericem.studies.analysis.SobolIndices`.  First-order
    indices not distinguishable from zero are drawn hatched.
    """
    fig = _figure(figsize=(7, 3.2 * len(results)), layout="constrained")
    for k, (q, r) in enumerate(results.items()):
        ax = fig.add_subplot(len(results), 1, k + 1)
        x = np.arange(len(r.names))
        w = 0.38
        bars = ax.bar(x - w / 2, r.S1, w, yerr=r.S1_conf, capsize=2, color="tab:blue")
        for b, zero in zip(bars, r.S1_indistinguishable_from_zero):
            if zero:
                b.set_hatch("//")
                b.set_alpha(0.5)
        ax.bar(x + w / 2, r.ST, w, yerr=r.ST_conf, capsize=2, color="tab:orange")
        ax.set_xticks(x, r.names, rotation=45, ha="right")
        ax.axhline(0, color="k", lw=0.6)
        ax.set_ylabel("index")
        ax.set_title(f"{q} (N = {r.n}, {int(100 * r.conf_level)}% bootstrap CI)", fontsize=9)
        from matplotlib.patches import Patch

        ax.legend(
            handles=[
                Patch(color="tab:blue", label="S_i"),
                Patch(facecolor="tab:blue", alpha=0.5, hatch="//", label="S_i, CI contains 0"),
                Patch(color="tab:orange", label="S_Ti"),
            ],
            fontsize=8,
        )
    return _save(fig, out)


def s2_heatmap(results: Mapping[str, Any], out: str | os.PathLike[str]) -> Path:
    """Heatmap of the second-order indices S_ij (upper triangle), one panel per QoI."""
    fig = _figure(figsize=(5.5 * len(results), 5), layout="constrained")
    for k, (q, r) in enumerate(results.items()):
        ax = fig.add_subplot(1, len(results), k + 1)
        m = np.array(r.S2, dtype=float)
        lim = float(np.nanmax(np.abs(m))) if np.isfinite(m).any() else 1.0
        im = ax.imshow(
            np.ma.masked_invalid(m), cmap="RdBu_r", vmin=-lim, vmax=lim, origin="upper"
        )  # diverging: negative S_ij are estimator noise
        d = len(r.names)
        ax.set_xticks(range(d), r.names, rotation=90)
        ax.set_yticks(range(d), r.names)
        ax.set_title(f"S_ij of {q}")
        fig.colorbar(im, ax=ax, shrink=0.8)
    return _save(fig, out)


def joint(
    x: np.ndarray,
    y: np.ndarray,
    out: str | os.PathLike[str],
    xlabel: str = "t_f [yr]",
    ylabel: str = "t_F [yr]",
    censored: np.ndarray | None = None,
    log: bool = False,
) -> Path:
    """Joint distribution (hexbin, scatter for small n) with marginal histograms; with
    ``log``, on log axes with log-spaced bins (positive values only)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if log and (np.any(x <= 0) or np.any(y <= 0)):
        raise ValueError("log axes need positive values")
    fig = _figure(figsize=(6, 6))
    gs = fig.add_gridspec(2, 2, width_ratios=(4, 1), height_ratios=(1, 4), hspace=0.05, wspace=0.05)
    ax = fig.add_subplot(gs[1, 0])
    top = fig.add_subplot(gs[0, 0], sharex=ax)
    right = fig.add_subplot(gs[1, 1], sharey=ax)
    scale = "log" if log else "linear"
    if x.size >= 2000:
        hb = ax.hexbin(x, y, gridsize=50, mincnt=1, cmap="viridis", xscale=scale, yscale=scale, bins="log")
        cax = ax.inset_axes([0.58, 0.07, 0.36, 0.03])
        fig.colorbar(hb, cax=cax, orientation="horizontal")
        cax.set_title("runs per cell", fontsize=7)
        cax.tick_params(labelsize=6)
    else:
        ax.scatter(x, y, s=6, alpha=0.6)
    if censored is not None and np.any(censored):
        ax.scatter(
            x[censored],
            y[censored],
            s=8,
            marker="x",
            color="tab:red",
            label=f"censored (t_max substituted): {int(np.sum(censored))}",
        )
        ax.legend(fontsize=8)
    ax.set_xscale(scale)
    ax.set_yscale(scale)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    bx = np.geomspace(x.min(), x.max(), 51) if log else 50
    by = np.geomspace(y.min(), y.max(), 51) if log else 50
    top.hist(x, bins=bx, color="tab:blue")
    right.hist(y, bins=by, orientation="horizontal", color="tab:blue")
    top.tick_params(labelbottom=False)
    right.tick_params(labelleft=False)
    return _save(fig, out)


def histograms(
    values: Mapping[str, np.ndarray],
    out: str | os.PathLike[str],
    fits: Mapping[str, Mapping[str, float] | None] | None = None,
    log: bool = False,
    notes: Mapping[str, str] | None = None,
) -> Path:
    """Histogram (density) of each quantity with its fitted log-normal density. With
    ``log`` the x axis is logarithmic and the density is per unit of ln(value), where
    the fitted log-normal is the normal density N(mu, sigma) of ln(value)."""
    from scipy import stats

    fig = _figure(figsize=(4.5 * len(values), 3.6), layout="constrained")
    for k, (name, v) in enumerate(values.items()):
        ax = fig.add_subplot(1, len(values), k + 1)
        v = np.asarray(v, float)
        fit = (fits or {}).get(name)
        label = "runs" + (f" ({notes[name]})" if notes and name in notes else "")
        if log:
            if np.any(v <= 0):
                raise ValueError(f"log axes need positive values: {name} has {int(np.sum(v <= 0))} value(s) <= 0")
            edges = np.geomspace(v.min(), v.max(), 61)
            counts, _ = np.histogram(v, bins=edges)
            dens = counts / (v.size * np.diff(np.log(edges)))
            ax.stairs(dens, edges, fill=True, alpha=0.6, label=label)
            ax.set_xscale("log")
            if fit:
                grid = np.geomspace(v.min(), v.max(), 400)
                ax.plot(grid, stats.norm.pdf(np.log(grid), fit["mu"], fit["sigma"]), "k-", label=_fit_label(fit))
            ax.set_ylabel("density per unit ln")
        else:
            ax.hist(v, bins=60, density=True, alpha=0.6, label=label)
            if fit:
                grid = np.linspace(max(v.min(), 1e-12), v.max(), 400)
                ax.plot(grid, stats.lognorm.pdf(grid, fit["s"], scale=fit["scale"]), "k-", label=_fit_label(fit))
            ax.set_ylabel("density")
        ax.set_xlabel(_axis_label(name))
        ax.legend(fontsize=7)
    return _save(fig, out)


def _axis_label(name: str) -> str:
    """A QoI's axis label: the column's times (t_f, t_F, t_F - t_f) are in years."""
    return f"{name} [yr]" if name.startswith("t_") else name


def _fit_label(fit: Mapping[str, float]) -> str:
    ks = fit.get("ks_distance")
    return f"log-normal mu={fit['mu']:.3g} sigma={fit['sigma']:.3g}" + ("" if ks is None else f", KS {ks:.3f}")


def convergence(conv: pd.DataFrame, out: str | os.PathLike[str]) -> Path:
    """S_i and S_Ti against N (log2 axis) for each input, from ``sobol_convergence``, with
    the S_Ti's 95 % bootstrap band."""
    import matplotlib

    qois = list(dict.fromkeys(conv["qoi"]))
    fig = _figure(figsize=(6 * len(qois), 4), layout="constrained")
    for k, q in enumerate(qois):
        ax = fig.add_subplot(1, len(qois), k + 1)
        c = conv[conv["qoi"] == q]
        for j, (name, g) in enumerate(c.groupby("input", sort=False)):
            # tab20: distinct colours for up to 20 inputs (the default cycle repeats at 10)
            line = ax.plot(g["N"], g["S1"], "-o", ms=3, label=f"S {name}", color=matplotlib.colormaps["tab20"](j % 20))[
                0
            ]
            ax.plot(g["N"], g["ST"], "--", color=line.get_color())
            if "ST_conf" in g:
                ax.fill_between(
                    g["N"], g["ST"] - g["ST_conf"], g["ST"] + g["ST_conf"], color=line.get_color(), alpha=0.12, lw=0
                )
        ax.set_xscale("log", base=2)
        ax.set_xlabel("Sobol' base size N")
        ax.set_ylabel("index (solid S_i, dashed S_Ti)")
        ax.set_title(q)
        ax.legend(fontsize=6, ncol=2)
    return _save(fig, out)


# ---------------------------------------------------------------------------------------
def _plot_tornado(study: Any, out: Path) -> Path:
    from .analysis import local_sensitivities

    return tornado(local_sensitivities(study), out)


def _sobol_prefix(study: Any, n: int | None) -> int:
    """The base size a Sobol' figure uses: ``n``, or the largest finished prefix."""
    from .analysis import IncompleteStudyError, finished_prefix

    if n is not None:
        return n
    m = finished_prefix(study)
    if m is None:
        raise IncompleteStudyError(
            f"no finished prefix of {study.path} yet; run `pericem study run {study.path}` first"
        )
    return m


def sobol_panels(study: Any, n: int | None = None, transform: str = "none") -> dict[str, Any]:
    """The Sobol' indices of every QoI on the prefix ``n`` (the largest finished by
    default), keyed by the analysed quantity's label: ``"log t_F"`` under
    ``transform="log"``, so a figure's panel titles say what was analysed."""
    from .analysis import sobol_indices

    m = _sobol_prefix(study, n)
    panels = (sobol_indices(study, q, n=m, transform=transform) for q in study.definition.model_spec.qois)
    return {r.qoi: r for r in panels}


def _plot_sobol_bars(study: Any, out: Path, n: int | None = None, transform: str = "none") -> Path:
    return sobol_bars(sobol_panels(study, n, transform), out)


def _plot_s2(study: Any, out: Path, n: int | None = None, transform: str = "none") -> Path:
    return s2_heatmap(sobol_panels(study, n, transform), out)


def _plot_convergence(study: Any, out: Path, n: int | None = None, transform: str = "none") -> Path:
    import pandas as pd

    from .analysis import sobol_convergence

    m = _sobol_prefix(study, n)
    conv = pd.concat(
        [
            sobol_convergence(study, q, n_min=min(16, m), n=m, transform=transform)
            for q in study.definition.model_spec.qois
        ]
    )
    return convergence(conv, out)


def _plot_joint(study: Any, out: Path, transform: str = "none") -> Path:
    from .analysis import uncertainty_values

    vals = uncertainty_values(study)
    qois = list(study.definition.model_spec.qois)
    if len(qois) < 2:
        raise ValueError(f"joint plot needs two QoIs; model {study.definition.model} has {qois}")
    (x, cx), (y, cy) = vals[qois[0]], vals[qois[1]]
    return joint(
        x, y, out, xlabel=_axis_label(qois[0]), ylabel=_axis_label(qois[1]), censored=cx | cy, log=transform == "log"
    )


def _plot_histograms(study: Any, out: Path, transform: str = "none") -> Path:
    """Each QoI with the t_max substitution (as the summary), and the warning time over
    the runs where it was observed: a run that never cracked has none (its substituted
    t_F - t_f is t_max - t_max = 0), and a run that did not fail has only a bound."""
    from .analysis import WARNING_TIME, lognormal_fit, uncertainty_values

    vals, notes = {}, {}
    for k, (v, cens) in uncertainty_values(study).items():
        if k == WARNING_TIME and cens.any():
            notes[k] = f"{int(cens.sum())} without an observed value left out"
            v = v[~cens]
        vals[k] = v
    return histograms(vals, out, {k: lognormal_fit(v) for k, v in vals.items()}, log=transform == "log", notes=notes)


def failure_probability(result: Mapping[str, Any], out: str | os.PathLike[str]) -> Path:
    """P(T <= t) of each QoI with its pointwise band (failure_probability.py)."""
    fig = _figure(figsize=(6.4, 4.2), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for k, (q, entry) in enumerate(result["qois"].items()):
        c = entry["curve"]
        colour = f"C{k}"
        ax.step(c["t"], c["P"], where="post", color=colour, label=f"P({q} <= t)")
        ax.fill_between(c["t"], c["P_lo"], c["P_hi"], step="post", color=colour, alpha=0.25, lw=0)
    if result.get("t_max") is not None:
        ax.axvline(result["t_max"], color="0.5", lw=0.8, ls=":")
    ax.set_xscale("log")
    ax.set_xlabel("t [yr]")
    ax.set_ylabel("probability")
    ax.set_ylim(0, 1)
    ax.set_title(
        f"{result['n_runs']} runs, {100 * result['conf_level']:g} % pointwise bands ({result['interval']})", fontsize=8
    )
    ax.legend(fontsize=8)
    return _save(fig, out)


def _plot_failure_probability(study: Any, out: Path, n: int | None = None) -> Path:
    from .failure_probability import study_failure_probability

    qois = [q for q in ("t_f", "t_F") if q in study.definition.model_spec.qois] or list(
        study.definition.model_spec.qois
    )
    if study.definition.sampler == "sobol":
        n = _sobol_prefix(study, n)
    return failure_probability(study_failure_probability(study, qois, n=n), out)


def paired(panels: Mapping[str, Mapping[str, Any]], out: str | os.PathLike[str]) -> Path:
    """Two studies on one design, one row of panels per QoI: B against A with the line
    B = A (log axes for a positive QoI), and the change against the input it depends on
    most (``paired.paired_panels``)."""
    if not panels:
        raise ValueError("no QoI has two rows uncensored in both studies")
    fig = _figure(figsize=(9, 3.6 * len(panels)), layout="constrained")
    for k, (q, p) in enumerate(panels.items()):
        ax = fig.add_subplot(len(panels), 2, 2 * k + 1)
        ax.scatter(p["a"], p["b"], s=4, alpha=0.4, color="tab:blue", rasterized=True)
        lo = float(min(p["a"].min(), p["b"].min()))
        hi = float(max(p["a"].max(), p["b"].max()))
        ax.plot([lo, hi], [lo, hi], color="k", lw=0.8, label="B = A")
        if p["positive"]:
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel(f"{q}, A = {p['label_a']}", fontsize=8)
        ax.set_ylabel(f"{q}, B = {p['label_b']}", fontsize=8)
        ax.legend(fontsize=8)
        ax = fig.add_subplot(len(panels), 2, 2 * k + 2)
        ax.scatter(p["input_values"], p["change"], s=4, alpha=0.4, color="tab:red", rasterized=True)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel(f"{p['input']} (largest eta^2 = {p['eta2']:.2f})")
        ax.set_ylabel(p["change_label"])
    return _save(fig, out)


FIGURE_KINDS: Mapping[str, tuple[Any, Callable[..., Path]]] = MappingProxyType(
    {
        "tornado": ("oat", _plot_tornado),
        "sobol-bars": ("sobol", _plot_sobol_bars),
        "s2-heatmap": ("sobol", _plot_s2),
        "convergence": ("sobol", _plot_convergence),
        "joint": ("lhs", _plot_joint),
        "histograms": ("lhs", _plot_histograms),
        "failure-probability": (("lhs", "sobol"), _plot_failure_probability),
    }
)


# the LHS figures that draw QoIs on axes: --log puts those axes on a log scale
LOG_AXES_KINDS = ("joint", "histograms")


def _samplers(kind: str) -> tuple[str, ...]:
    need = FIGURE_KINDS[kind][0]
    return need if isinstance(need, tuple) else (need,)


def plot_study(
    study: Any, kind: str, out: str | os.PathLike[str], *, n: int | None = None, transform: str = "none"
) -> Path:
    """Write figure ``kind`` of ``study`` to ``out`` (PNG). A Sobol' figure uses the
    prefix of base size ``n``, by default the largest finished one (the whole design
    once it has run), and may show the indices of log QoI (``transform="log"``). The
    PNG's metadata records the study's provenance (`pericem.provenance.savefig`)."""
    from ..provenance import figure_subject, study_output_record

    with figure_subject(study_output_record(study)):
        return _plot_study(study, kind, out, n=n, transform=transform)


def _plot_study(study: Any, kind: str, out: Path, *, n: int | None, transform: str) -> Path:
    """`plot_study` without the provenance context."""
    if kind not in FIGURE_KINDS:
        raise ValueError(f"kind: must be one of {', '.join(FIGURE_KINDS)} (got {kind!r})")
    fn = FIGURE_KINDS[kind][1]
    if study.definition.sampler not in _samplers(kind):
        raise ValueError(
            f"kind: {kind} needs a {' or '.join(_samplers(kind))} study (this one is {study.definition.sampler})"
        )
    sampler = study.definition.sampler
    if kind == "failure-probability":
        if transform != "none":
            raise ValueError("transform: not for the failure-probability figure")
        return fn(study, Path(out), n)
    if sampler == "sobol":
        return fn(study, Path(out), n, transform)
    if n is not None:
        raise ValueError(f"n: only for the Sobol' figures, not {kind}")
    if kind in LOG_AXES_KINDS:
        if transform not in ("none", "log"):
            raise ValueError(f"transform: must be none or log (got {transform!r})")
        return fn(study, Path(out), transform)
    if transform != "none":
        raise ValueError(f"transform: not for {kind}")
    return fn(study, Path(out))


def kinds() -> Sequence[str]:
    return tuple(FIGURE_KINDS)
