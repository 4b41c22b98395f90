"""Figures of the validation report, drawn with matplotlib and returned as inline SVG text.

Each function takes plain arrays and returns the ``<svg>`` element as a string, ready to be placed
in an HTML page: no XML prolog, no external references, text drawn as paths (so the figure looks
the same whatever fonts the reader's machine has), and ids made deterministic so that the same
run gives the same page. Long time series are decimated to at most :data:`MAX_POINTS` points per
line, which keeps a figure at a few tens of kilobytes.

The figures are built on :class:`matplotlib.figure.Figure` directly, not through ``pyplot``, so
drawing a report leaves no global state behind and needs no display.
"""

from __future__ import annotations

import io
import math
import re
from collections.abc import Sequence

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

#: points per plotted line at most: a 9 s trajectory drawn at 300 points is smooth at page width
MAX_POINTS = 300
#: MuJoCo's values are drawn as markers, this many per line
MARKERS_PER_LINE = 24
#: width of every figure, inches (the page's content column is about 1000 px wide)
FIG_WIDTH = 10.0

# Colour-blind safe colours (Okabe-Ito, then Tol's muted) for joints and engine pairs.
COLOURS = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000",
           "#882255", "#44AA99", "#999933", "#7F7F7F")
TOLERANCE_COLOUR = "#C0141C"

_RC = {
    "svg.fonttype": "path",  # glyphs as paths: identical rendering without the fonts installed
    "svg.hashsalt": "zrp-report",  # deterministic element ids
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.grid": True,
    "grid.color": "#dddddd",
    "grid.linewidth": 0.6,
}


def to_svg(fig: Figure) -> str:
    """The figure as an inline ``<svg>`` element (prolog, doctype and metadata stripped)."""
    buf = io.StringIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
    text = buf.getvalue()
    text = text[text.index("<svg"):]
    # the <metadata> block (RDF of the creator) is of no use inline
    text = re.sub(r"<metadata>.*?</metadata>\s*", "", text, flags=re.S)
    return text.strip()


def _figure(height: float, ncols: int = 1) -> tuple[Figure, list]:
    with matplotlib.rc_context(_RC):
        fig = Figure(figsize=(FIG_WIDTH, height), layout="constrained")
        axes = fig.subplots(1, ncols, squeeze=False)[0]
    return fig, list(axes)


def decimate(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` evenly spread samples of ``n``, first and last kept."""
    if n <= max_points:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))


def error_histogram(
    quantity: str,
    pairs: Sequence[tuple[str, object, float]],
    tolerance: float,
    title: str | None = None,
    xlim: tuple[float, float] | None = None,
) -> str:
    """Distribution of the per-state relative errors of one quantity, one line per engine pair.

    The counts are already binned (:class:`zrp.validation.compare.ErrorHistogram`, log-spaced bins
    :data:`zrp.validation.compare.ERROR_BINS`) and drawn on a log axis; errors that are exactly zero
    (identical results) cannot be placed on it and are counted in the legend instead, as are
    non-finite ones. The tolerance is drawn as a vertical line.

    Args:
        quantity: the quantity's name, for the title.
        pairs: ``(label, histogram, max_rel)`` per engine pair.
        tolerance: the relative tolerance (0: no line).
        title: the figure's title (default: the quantity).
        xlim: the x-axis range, the same for every figure of a report (default: the populated
            bins and the tolerance, whole decades).

    Returns:
        The figure as SVG text.
    """
    from .compare import ERROR_BINS

    with matplotlib.rc_context(_RC):
        # fixed axes box (not constrained layout) so that every histogram of the page lines up
        # the legend needs about 0.4 in per engine pair
        height = max(2.6, 0.4 * len(pairs) + 0.9)
        fig = Figure(figsize=(FIG_WIDTH, height))
        ax = fig.add_axes((0.075, 0.5 / height, 0.56, 1 - 0.75 / height))
        populated = False
        for k, (label, hist, worst) in enumerate(pairs):
            extra = []
            if hist.zeros:
                extra.append(f"{hist.zeros} exactly 0")
            if hist.nonfinite:
                extra.append(f"{hist.nonfinite} not finite")
            top = f"max {sci(float(worst), strip=False)}" if hist.total else "no states"
            text = f"{label}\n{top}" + (f" ({', '.join(extra)})" if extra else "")
            colour = COLOURS[k % len(COLOURS)]
            if hist.counts.any():
                populated = True
                ax.stairs(hist.counts, ERROR_BINS, linewidth=1.6, color=colour, label=text)
            else:
                ax.plot([], [], color=colour, linewidth=1.6, label=text)
        if tolerance > 0:
            ax.axvline(tolerance, color=TOLERANCE_COLOUR, linestyle="--", linewidth=1.4,
                       label=f"tolerance {sci(tolerance)}")
        if xlim is None:
            xlim = decade_range([h for _, h, _ in pairs], tolerance)
        ax.set_xscale("log")
        ax.set_xlim(*xlim)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("relative error per state")
        ax.set_ylabel("states")
        ax.set_title(title or quantity, loc="left", fontweight="bold")
        if not populated:
            ax.text(0.5, 0.5, "every error is exactly 0 or not finite", transform=ax.transAxes,
                    ha="center", va="center")
        ax.legend(loc="upper left", bbox_to_anchor=(1.03, 1.02), frameon=False, labelspacing=0.9)
        return to_svg(fig)


#: how the worked example draws other engines over zrp's solid lines, in order: matplotlib
#: keyword arguments (the colour is the joint's, or dark grey for lines), and its legend words
_OVERLAYS = (
    ("dashed", {"linestyle": (0, (4, 3)), "linewidth": 0.8, "color": "#222222"}),
    ("circles", {"linestyle": "none", "marker": "o", "markersize": 4.5}),
    ("dotted", {"linestyle": (0, (1, 2)), "linewidth": 1.2, "color": "#222222"}),
    ("squares", {"linestyle": "none", "marker": "s", "markersize": 4.0}),
    ("triangles", {"linestyle": "none", "marker": "^", "markersize": 4.5}),
    ("crosses", {"linestyle": "none", "marker": "x", "markersize": 4.5}),
    ("dash-dot", {"linestyle": (0, (5, 2, 1, 2)), "linewidth": 0.8, "color": "#222222"}),
    ("diamonds", {"linestyle": "none", "marker": "D", "markersize": 3.5}),
)
#: the legend words of the overlay styles, in order
OVERLAY_STYLES = tuple(name for name, _ in _OVERLAYS)


def _overlay_style(k: int, colour: str) -> tuple[dict, bool]:
    """Line keywords of the k-th overlay (cycling), and whether it is drawn as markers."""
    style = dict(_OVERLAYS[k % len(_OVERLAYS)][1])
    markers = "marker" in style
    if markers:
        style.update(markerfacecolor="none", markeredgecolor=colour, markeredgewidth=1.0)
    return style, markers


def decade_range(histograms, tolerance: float) -> tuple[float, float]:
    """An x-axis for histograms of relative errors: whole decades around their populated bins
    and a decade either side of the tolerance (at least two decades)."""
    from .compare import ERROR_BINS as edges

    marks = [tolerance / 10, tolerance * 10] if tolerance > 0 else []
    for h in histograms:
        filled = np.flatnonzero(h.counts)
        if filled.size:
            marks += [edges[filled[0]], edges[filled[-1] + 1]]
    if not marks:
        return 1e-16, 1e-8
    lo = math.floor(math.log10(min(marks)) + 1e-9)
    hi = max(math.ceil(math.log10(max(marks)) - 1e-9), lo + 2)
    return 10.0**lo, 10.0**hi


def joint_series(
    t: np.ndarray,
    values: np.ndarray,
    *,
    ylabel: str,
    overlays: Sequence[tuple[str, np.ndarray]] = (),
    main_label: str = "zrp",
) -> str:
    """One of the paper's Figures 5 to 8: joint quantities against time, two panels.

    Panel (a) shows joints 1 to 3, panel (b) joints 4 to n, as the paper splits them. Other
    engines' values are overlaid in the joint's colour, each in its own style
    (:data:`OVERLAY_STYLES`: dashed, circles, dotted, squares, ...).

    Args:
        t: times, shape (T,).
        values: shape (T, n), drawn as solid lines.
        ylabel: y axis label with units.
        overlays: ``(label, values (T, n))`` of other engines, drawn over the solid lines.
        main_label: legend name of the solid lines.

    Returns:
        The figure as SVG text.
    """
    t = np.asarray(t, dtype=float)
    values = np.asarray(values, dtype=float)
    n = values.shape[1]
    groups = [range(0, min(3, n)), range(3, n)] if n > 3 else [range(n)]
    idx = decimate(t.size)
    every = decimate(t.size, MARKERS_PER_LINE)
    with matplotlib.rc_context(_RC):
        fig, axes = _figure(2.7, len(groups))
        for p, (ax, joints) in enumerate(zip(axes, groups, strict=True)):
            for j in joints:
                colour = COLOURS[j % len(COLOURS)]
                ax.plot(t[idx], values[idx, j], color=colour, linewidth=2.0,
                        label=f"joint {j + 1}")
                for k, (_, other) in enumerate(overlays):
                    style, markers = _overlay_style(k, colour)
                    at = every if markers else idx
                    if markers:  # staggered, so that coinciding markers stay visible
                        at = at[(k * 3) % max(1, len(at)):]
                    ax.plot(t[at], np.asarray(other, float)[at, j], **style)
            ax.set_xlabel("time t (s)")
            ax.set_ylabel(ylabel)
            ax.set_xlim(t[0], t[-1])
            letter = "ab"[p] if len(groups) > 1 else ""
            span = f"joints {joints[0] + 1}-{joints[-1] + 1}" if len(joints) > 1 \
                else f"joint {joints[0] + 1}"
            ax.set_title(f"({letter}) {span}" if letter else span, loc="left")
        # one legend for both panels: the joints' colours, then the engines' line styles
        handles = [Line2D([], [], color=COLOURS[j % len(COLOURS)], linewidth=2.0)
                   for j in range(n)]
        labels = [f"joint {j + 1}" for j in range(n)]
        if overlays:
            handles.append(Line2D([], [], color="#555555", linewidth=2.0))
            labels.append(f"{main_label} (solid)")
        for k, (label, _) in enumerate(overlays):
            style, _ = _overlay_style(k, "#555555")
            handles.append(Line2D([], [], **style))
            labels.append(f"{label} ({OVERLAY_STYLES[k % len(OVERLAY_STYLES)]})")
        fig.legend(handles, labels, loc="outside upper center", ncols=min(len(labels), 7),
                   frameon=False)
        return to_svg(fig)


def sci(x: float, digits: int = 3, strip: bool = True) -> str:
    """``x`` in scientific notation with a compact exponent: ``1.23e-9``, not ``1.23e-09``.

    Args:
        x: the number; 0, inf and NaN are spelled ``0``, ``inf``, ``nan``.
        digits: significant digits.
        strip: drop trailing zeros of the mantissa (``1e-9`` rather than ``1.00e-9``).
    """
    x = float(x)
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    mantissa, exponent = f"{x:.{digits - 1}e}".split("e")
    if strip and "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"
