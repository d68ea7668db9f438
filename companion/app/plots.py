"""PNG plots of an analysis summary and of Allan curves (matplotlib, Agg backend; the `plots` extra)."""

import importlib.util
from pathlib import Path
from typing import Callable

import numpy as np

from companion.domain.exceptions import NorthFinderError
from companion.northfinding.circular import MAX_ERROR_DEG, wrap_180


NO_MATPLOTLIB_NOTE = "no plots: matplotlib is not installed (a plain install leaves it out; pip install 'north-finder[plots]' adds it)"
"""The one line `analyze` and `allan` print (on stderr, exit status unchanged) when they go without plots."""


def matplotlib_installed() -> bool:
    """True when matplotlib can be imported (the `plots` extra); a plain install has none."""
    return importlib.util.find_spec("matplotlib") is not None


def require_matplotlib() -> None:
    """Raise NorthFinderError (exit status 2) unless matplotlib is installed: a plain install has none."""
    if not matplotlib_installed():
        raise NorthFinderError("plots need matplotlib, which a plain install leaves out: pip install 'north-finder[plots]', or pass --no-plots")


def _pyplot():
    require_matplotlib()
    import matplotlib  # lazy: matplotlib (the `plots` extra) costs some 30 MB; only plotting commands load it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: matplotlib (the `plots` extra) costs some 30 MB; only plotting commands load it

    return plt


def plot_analysis(summary: dict, path_for: Callable[[str], Path]) -> list[Path]:
    """per_lap.png, histograms.png and (with a reference) rms_vs_laps.png, each at path_for(name)."""
    plt = _pyplot()
    files = []
    ref = summary.get("reference_deg")
    region = summary.get("t_test_region_deg")
    laps_deg = np.array([np.nan if v is None else v for v in summary["per_lap_heading_deg"]], dtype=float)
    centre = next((c for c in (ref, summary["heading_deg"]) if c is not None), None)
    if centre is None:
        finite = np.radians(laps_deg[np.isfinite(laps_deg)])
        centre = float(np.degrees(np.arctan2(np.sin(finite).sum(), np.cos(finite).sum())) % 360.0) if finite.size else 0.0
    per_lap = _around(centre, laps_deg)

    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(np.arange(per_lap.size), per_lap, "o", ms=4, label="per-lap estimate")
    if ref is not None:
        ax.axhline(ref, color="g", label=f"reference {ref:.2f} deg")
    if summary["heading_deg"] is not None:
        ax.axhline(_around(centre, summary["heading_deg"]), color="r", ls="--", label=f"combined {summary['heading_deg']:.2f} deg")
    else:
        ax.plot([], [], " ", label=f"combined: none ({summary.get('quality', 'rejected')})")
    _within_half_circle(ax.get_ylim, ax.set_ylim, centre)
    ax.set_xlabel("lap")
    ax.set_ylabel(f"heading (deg, within +-180 of {centre:.1f})")
    ax.legend()
    ax.set_title("Per-lap initial azimuth (paper method)")
    files.append(_save(fig, path_for("per_lap.png")))

    boot = [np.nan if v is None else v for v in summary["bootstrap"]["azimuth_deg"]]
    middle = region["centre_deg"] if region is not None else centre
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, data, title in ((axes[0], per_lap, "Figure 10: per-lap estimates"), (axes[1], boot, "Figure 11: bootstrap laps")):
        d = _around(middle, data)
        d = d[np.isfinite(d)]
        if region is not None and not region["covers_circle"]:
            for v in (region["lower_deg"], region["upper_deg"]):
                ax.axvline(v, color="k", ls="--")
        ax.hist(d, bins=30)
        _within_half_circle(ax.get_xlim, ax.set_xlim, middle)
        ax.set_title(title + (" (t-test region: the whole circle)" if region is not None and region["covers_circle"] else ""))
        ax.set_xlabel(f"heading (deg, within +-180 of {middle:.1f})")
    axes[0].set_ylabel("count")
    files.append(_save(fig, path_for("histograms.png")))

    if "distinct_laps" in summary:
        honest = summary["distinct_laps"]
        k = np.array(honest["laps"])
        fig, ax = plt.subplots(figsize=(8, 5))
        kb = np.arange(1, len(summary["paper_bootstrap_rms_deg"]) + 1)
        ax.plot(kb, summary["paper_bootstrap_rms_deg"], "-", label="paper bootstrap (medians over all laps)")
        ax.plot(k, honest["rms_deg"], "o-", ms=3, label="distinct laps (honest)")
        ax.fill_between(k, honest["ci_low_deg"], honest["ci_high_deg"], alpha=0.25, label="95 % interval")
        crb = summary["cramer_rao_deg"]
        ax.plot(crb["laps"], crb["one_axis_gx"], "k:", label="Cramér-Rao bound, gx white noise")
        ax.axhline(summary["threshold_deg"], color="gray", lw=0.8)
        ax.set_yscale("log")
        ax.set_ylim(top=min(ax.get_ylim()[1], MAX_ERROR_DEG))
        ax.set_xlabel("laps")
        ax.set_ylabel("RMS heading error (deg)")
        top = ax.secondary_xaxis("top", functions=(lambda x: x * summary["lap_duration_s"] / 3600, lambda h: h * 3600 / summary["lap_duration_s"]))
        top.set_xlabel("acquisition time (h)")
        ax.legend(fontsize=8)
        files.append(_save(fig, path_for("rms_vs_laps.png")))
    return files


def plot_allan(curves: dict, figures: dict, path) -> Path:
    """curves: axis name -> (tau_s, adev); figures: axis name -> AllanFigures. Slope lines as in Figure A2."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, (tau, adev) in curves.items():
        line, = ax.loglog(tau, adev, "o-", ms=3, label=name)
        f = figures[name]
        ax.loglog(tau, f.white_noise / np.sqrt(tau), ":", color=line.get_color(), lw=0.8)
        ax.axhline(f.bias_instability, color=line.get_color(), ls="--", lw=0.6)
        if f.rate_random_walk is not None:
            ax.loglog(tau, f.rate_random_walk * np.sqrt(tau / 3.0), "-.", color=line.get_color(), lw=0.8)
    ax.set_xlabel("tau (s)")
    ax.set_ylabel("Allan deviation")
    ax.legend()
    ax.set_title("Overlapping Allan deviation (dotted -1/2, dashed floor, dash-dot +1/2)")
    return _save(fig, Path(path))


def _around(centre_deg: float, angles_deg) -> np.ndarray:
    """Angles as the equivalent within +-180 deg of centre_deg, so a circular spread plots as one cluster."""
    return centre_deg + wrap_180(np.asarray(angles_deg, dtype=float) - centre_deg)


def _within_half_circle(get_limits, set_limits, centre_deg: float) -> None:
    """Clip an axis of headings to centre +-180 deg (autoscale margins would go beyond)."""
    low, high = get_limits()
    set_limits(max(low, centre_deg - MAX_ERROR_DEG), min(high, centre_deg + MAX_ERROR_DEG))


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt  # lazy: as above

    plt.close(fig)
    return path
