"""Matplotlib figures of profiles and spectra (matplotlib is imported lazily).

Every function draws into ``ax`` when given; with ``ax=None`` it creates a
:class:`matplotlib.figure.Figure` directly (no pyplot, so no GUI window and no
global state: safe in scripts, tests and worker processes) and returns the
axes; save it with ``ax.figure.savefig(path)``.

Plots take data and never compute physics: this module imports the spectra
(:mod:`roadsurf.psd`, :mod:`roadsurf.isotropic`) and :mod:`roadsurf.files`
(atomic figure files) but none of the data modules. A profile, surface,
set of tracks or coherence fit is described by the attributes and methods
the figure reads (the ``...Like`` protocols below), so ``Tracks.plot`` and
``CoherenceFit.plot`` can call this module without an import circle.
Physics such as the target coherence of a set of tracks stays in the model
(:meth:`roadsurf.Tracks.target_coherence`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from .isotropic import isotropic_spectrum
from .paths import atomic_path
from .psd import ISO_BAND, ISO_N0, RoadPSD, iso_class_label

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure


class ProfileLike(Protocol):
    """What a profile figure reads (e.g. :class:`roadsurf.Profile`)."""

    x: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None
    method: str | None

    def rms(self) -> float: ...

    def estimate_psd(self, **kwargs: Any) -> tuple[np.ndarray, np.ndarray]: ...

    def classify(self, **kwargs: Any) -> Any: ...


class SurfaceLike(Protocol):
    """What a surface figure reads (e.g. :class:`roadsurf.Surface`)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None
    method: str | None

    def rms(self) -> float: ...

    def track(self, y: float) -> ProfileLike: ...


class TracksLike(Protocol):
    """What a wheel-tracks figure reads (e.g. :class:`roadsurf.Tracks`)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    psd: RoadPSD | None
    coherence: str | None
    n_tracks: int
    nx: int

    def estimate_coherence(self, i: int = 0, j: int = 1, **kwargs: Any) -> Any: ...

    def target_coherence(self, n: Any, b: float) -> np.ndarray | None: ...


class CoherenceFitLike(Protocol):
    """What a coherence-fit figure reads (e.g. :class:`roadsurf.CoherenceFit`)."""

    n: np.ndarray
    b: np.ndarray
    target: np.ndarray
    model: str
    values: dict[str, float]
    max_error: float

    def __call__(self, n: Any, b: Any) -> np.ndarray: ...


__all__ = [
    "CoherenceFitLike",
    "ProfileLike",
    "SurfaceLike",
    "TracksLike",
    "class_boundaries",
    "new_figure",
    "plot_class_bands",
    "plot_profile",
    "plot_profile_summary",
    "plot_psd",
    "save_figure",
]

_CLASSES = "ABCDEFGH"


def class_boundaries() -> np.ndarray:
    """ISO 8608 class boundaries ``Gd(n0)`` in m^3: ``8e-6 * 4**k``, k = 0..8.

    Class A spans the first two values (8e-6 to 32e-6), B the next (32e-6 to
    128e-6), ... H (131072e-6 to 524288e-6); each class value
    (:data:`roadsurf.ISO_CLASSES`) is the geometric mean of its band.
    """
    return 8e-6 * 4.0 ** np.arange(9)


def new_figure(nrows: int = 1, ncols: int = 1, figsize: tuple[float, float] = (7.0, 4.0),
               **kwargs: Any) -> tuple[Figure, Any]:
    """A pyplot-free figure and its axes (``Figure.subplots``); non-interactive."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.subplots(nrows, ncols, **kwargs)


def save_figure(fig: Figure, path: Any, dpi: int = 150) -> None:
    """Save ``fig`` to ``path`` (format from the suffix) with the Agg renderer, atomically.

    Written to a temporary file in the same folder and renamed (as every roadsurf
    writer, :func:`roadsurf.paths.atomic_path`): a failed render leaves no partial file.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    with atomic_path(path, "path") as tmp:
        fig.savefig(tmp, dpi=dpi)


def plot_profile(profile: ProfileLike, ax: Axes | None = None, **line_kw: Any) -> Axes:
    """Plot a profile's heights ``z`` (mm) against ``x`` (m).

    Parameters
    ----------
    profile : ProfileLike
        The profile.
    ax : matplotlib Axes, optional
        Axes to draw into (new figure if None).
    **line_kw
        Passed to ``ax.plot``.

    Returns
    -------
    Axes
    """
    if ax is None:
        _, ax = new_figure()
    line_kw.setdefault("lw", 0.8)
    ax.plot(profile.x, profile.z * 1e3, **line_kw)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (mm)")
    ax.set_xlim(profile.x[0], profile.x[-1])
    bits = []
    if profile.psd is not None:
        cls = getattr(profile.psd, "road_class", None)
        bits.append(f"ISO 8608 class {cls}" if cls else type(profile.psd).__name__)
    if profile.method:
        bits.append(f"method {profile.method}")
    bits.append(f"rms {profile.rms() * 1e3:.3g} mm")
    ax.set_title(", ".join(bits), fontsize="medium")
    ax.grid(True, lw=0.3, alpha=0.6)
    return ax


def plot_class_bands(ax: Axes, n_range: tuple[float, float] = ISO_BAND, w: float = 2.0,
                     n0: float = ISO_N0, labels: bool = True) -> None:
    """Shade the ISO 8608 class bands A–H on log-log axes.

    Boundaries are ``8e-6 * 4**k * (n/n0)**(-w)`` m^3 (k = 0..8), sloping with
    the standard waviness ``w = 2``; alternate bands are shaded and each is
    labelled with its class letter at the right end of ``n_range``.
    """
    n = np.geomspace(n_range[0], n_range[1], 64)
    b = class_boundaries()
    shape = (n / n0) ** (-w)
    for k in range(8):
        lo, hi = b[k] * shape, b[k + 1] * shape
        ax.fill_between(n, lo, hi, color="0.85" if k % 2 == 0 else "0.93", lw=0, zorder=0)
        ax.plot(n, lo, color="0.6", lw=0.4, zorder=0.5)
        if labels:
            xl = n_range[1] / 1.15
            yl = np.sqrt(b[k] * b[k + 1]) * (xl / n0) ** (-w)
            ax.text(xl, yl, _CLASSES[k], ha="right", va="center", fontsize="small",
                    color="0.35", zorder=0.6, clip_on=True)
    ax.plot(n, b[-1] * shape, color="0.6", lw=0.4, zorder=0.5)


def plot_psd(n: Any, gd: Any, target: RoadPSD | None = None, ax: Axes | None = None,
             bands: bool = True, label: str = "estimate", frame: bool = True,
             **line_kw: Any) -> Axes:
    """Plot a one-sided PSD estimate on log-log axes over the ISO 8608 class bands.

    Parameters
    ----------
    n : array_like, shape (k,)
        Spatial frequencies, cycles/m (non-positive values are dropped).
    gd : array_like, shape (k,)
        One-sided PSD, m^3.
    target : RoadPSD, optional
        Target spectrum, drawn as a line over its band.
    ax : matplotlib Axes, optional
        Axes to draw into (new figure if None).
    bands : bool
        Shade and label the class bands A–H.
    label : str
        Legend label of the estimate.
    frame : bool
        Set the axis limits: x over the target band (or the data), y around
        every labelled line already on the axes inside that band. Pass False
        when adding more lines before a final framed call.

    Returns
    -------
    Axes
    """
    if ax is None:
        _, ax = new_figure()
    n = np.asarray(n, dtype=float)
    gd = np.asarray(gd, dtype=float)
    keep = (n > 0) & (gd > 0)
    if target is not None:
        lo, hi = target.n_min / 1.25, target.n_max * 1.25
    elif keep.any():
        lo, hi = n[keep].min(), n[keep].max()
    else:
        lo, hi = ISO_BAND
    if bands:
        plot_class_bands(ax, (lo, hi))
    line_kw.setdefault("lw", 0.8)
    if keep.any():
        ax.loglog(n[keep], gd[keep], label=label, **line_kw)
    if target is not None:
        nt = np.geomspace(target.n_min, target.n_max, 200)
        ax.loglog(nt, target(nt), "k--", lw=1.2, label="target")
    ax.set_xscale("log")
    ax.set_yscale("log")
    if frame:
        # frame every line on the axes inside the band (out-of-band leakage of an
        # estimate is not of interest)
        b_lo, b_hi = (lo, hi) if target is None else target.band
        vals = []
        for ln in ax.get_lines():
            xd = np.asarray(ln.get_xdata(), dtype=float)
            yd = np.asarray(ln.get_ydata(), dtype=float)
            if xd.shape != yd.shape or ln.get_label().startswith("_"):
                continue
            vals.append(yd[(xd >= b_lo) & (xd <= b_hi) & (yd > 0)])
        v = np.concatenate(vals) if vals else np.empty(0)
        ax.set_xlim(lo, hi)
        if v.size:
            ax.set_ylim(v.min() / 10.0, v.max() * 10.0)
    ax.set_xlabel("spatial frequency n (cycles/m)")
    ax.set_ylabel("Gd(n) (m$^3$)")
    ax.grid(True, which="major", lw=0.3, alpha=0.6)
    ax.legend(loc="lower left", fontsize="small")
    return ax


def plot_profile_summary(profile: ProfileLike, fig: Figure | None = None) -> Figure:
    """Two panels: the profile (top) and its Welch PSD over the class bands (bottom).

    The fitted ISO class (:meth:`Profile.classify`) is written in the PSD panel
    when the profile is long enough to be classified.
    """
    if fig is None:
        fig, _ = new_figure(2, 1, figsize=(7.0, 7.0))
        axes = fig.axes
    else:
        axes = fig.subplots(2, 1)
    plot_profile(profile, ax=axes[0])
    n, gd = profile.estimate_psd()
    plot_psd(n, gd, target=profile.psd, ax=axes[1])
    try:
        c = profile.classify()
    except ValueError:
        return fig
    axes[1].set_title(f"fitted: class {iso_class_label(c.gd0)}, Gd(n0) = "
                      f"{c.gd0 * 1e6:.4g}e-6 m$^3$, w = {c.w:.3g}", fontsize="medium")
    return fig


# ----------------------------------------------------------------------------
# 2D surfaces (roadsurf.surface.Surface)
# ----------------------------------------------------------------------------

def plot_surface(surface: SurfaceLike, ax: Axes | None = None, offsets: Any = None,
                 cmap: str = "RdBu_r") -> Axes:
    """Plan view of a surface: heights (mm) over x (m, horizontal) and y (m).

    A diverging colour map symmetric about 0 with a colour bar; optional
    wheel-track lines at the lateral ``offsets`` (m).

    Parameters
    ----------
    surface : SurfaceLike
        The surface, ``z`` of shape (ny, nx).
    ax : matplotlib Axes, optional
        Axes to draw into (new figure if None).
    offsets : array_like, optional
        Lateral positions (m) drawn as dashed lines.
    cmap : str
        Matplotlib colour map.

    Returns
    -------
    Axes
    """
    if ax is None:
        _, ax = new_figure(figsize=(9.0, 3.5))
    zmm = np.asarray(surface.z) * 1e3
    lim = float(np.max(np.abs(zmm))) or 1.0
    im = ax.imshow(zmm, origin="lower", aspect="auto", cmap=cmap, vmin=-lim, vmax=lim,
                   interpolation="nearest",
                   extent=(surface.x[0], surface.x[-1], surface.y[0], surface.y[-1]))
    ax.figure.colorbar(im, ax=ax, label="z (mm)", pad=0.01)
    for y in np.atleast_1d(offsets if offsets is not None else []):
        ax.axhline(float(y), color="k", ls="--", lw=0.8)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m, left +)")
    bits = []
    if surface.psd is not None:
        cls = getattr(surface.psd, "road_class", None)
        bits.append(f"ISO 8608 class {cls}" if cls else type(surface.psd).__name__)
    if surface.method:
        bits.append(f"method {surface.method}")
    bits.append(f"rms {surface.rms() * 1e3:.3g} mm")
    ax.set_title(", ".join(bits), fontsize="medium")
    return ax


def plot_surface_psd(surface: SurfaceLike, offsets: Any = None, ax: Axes | None = None,
                     bands: bool = True) -> Axes:
    """Welch PSDs of lines of a surface against the target line PSD.

    The lines at the lateral ``offsets`` (default: the centre line) are taken
    with :meth:`Surface.track`; with a target spectrum, both ``Gd`` on its
    band and the isotropic surface's line PSD below ``n_min`` (the leakage,
    :meth:`~roadsurf.isotropic.IsotropicSpectrum.line_psd`) are drawn.

    Parameters
    ----------
    surface : SurfaceLike
        The surface.
    offsets : array_like, optional
        Lateral positions of the lines, m (within the surface).
    ax : matplotlib Axes, optional
        Axes to draw into (new figure if None).
    bands : bool
        Shade the ISO 8608 class bands.

    Returns
    -------
    Axes
    """
    if ax is None:
        _, ax = new_figure()
    ys = np.atleast_1d(np.asarray([0.0] if offsets is None else offsets, dtype=float))
    first = True
    for y in ys:
        n, gd = surface.track(float(y)).estimate_psd()
        if first:
            plot_psd(n, gd, target=surface.psd, ax=ax, bands=bands, label=f"line y = {y:g} m")
            first = False
        else:
            keep = (n > 0) & (gd > 0)
            ax.loglog(n[keep], gd[keep], lw=0.8, label=f"line y = {y:g} m")
    if surface.psd is not None and surface.psd.bounded:
        iso = isotropic_spectrum(surface.psd)
        nl = np.geomspace(surface.psd.n_min / 1.25, surface.psd.n_min, 24)
        ax.loglog(nl, iso.line_psd(nl), "k:", lw=1.2, label="line PSD below n_min (leakage)")
    ax.legend(loc="lower left", fontsize="small")
    return ax


def plot_surface_summary(surface: SurfaceLike, offsets: Any = None,
                         fig: Figure | None = None) -> Figure:
    """Two panels: plan view with colour bar (top) and line PSDs vs target (bottom)."""
    if fig is None:
        fig, _ = new_figure(2, 1, figsize=(9.0, 8.0), height_ratios=(1.0, 1.3))
        axes = fig.axes
    else:
        axes = fig.subplots(2, 1)
    plot_surface(surface, ax=axes[0], offsets=offsets)
    plot_surface_psd(surface, offsets=offsets, ax=axes[1])
    return fig


__all__ += ["plot_surface", "plot_surface_psd", "plot_surface_summary"]


# ============================================================================
# Coherence fits and wheel tracks (roadsurf.coherence, roadsurf.tracks)
# ============================================================================

__all__ += ["plot_coherence_fit", "plot_tracks"]


def plot_coherence_fit(fit: CoherenceFitLike, ax: Axes | None = None) -> Axes:
    """Fitted closed-form coherence (lines) vs the fitted data (dots), per separation.

    Parameters
    ----------
    fit : CoherenceFitLike
        Result of :func:`roadsurf.fit_coherence`.
    ax : matplotlib Axes, optional
        Axes to draw into (new figure if None).

    Returns
    -------
    Axes
        ``gamma`` against ``n`` (cycles/m, log axis), one colour per separation.
    """
    if ax is None:
        _, ax = new_figure()
    n_dense = np.geomspace(fit.n.min(), fit.n.max(), 400)
    for i, b in enumerate(fit.b):
        color = f"C{i % 10}"
        ax.plot(fit.n, fit.target[i], ".", ms=2.5, color=color, alpha=0.6)
        ax.plot(n_dense, fit(n_dense, b), "-", lw=1.0, color=color, label=f"b = {b:g} m")
    ax.set_xscale("log")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_xlabel("spatial frequency n (cycles/m)")
    ax.set_ylabel("coherence $\\gamma$ (not squared)")
    vals = ", ".join(f"{k} = {v:.4g}" for k, v in fit.values.items())
    ax.set_title(f"{fit.model}: {vals}; max |error| {fit.max_error:.3g}", fontsize="medium")
    ax.grid(True, which="major", lw=0.3, alpha=0.6)
    ax.legend(fontsize="small", title="dots: target, lines: fit", title_fontsize="small")
    return ax


def plot_tracks(t: TracksLike, fig: Figure | None = None) -> Figure:
    """Two panels: the tracks (top) and the estimated coherence vs the target (bottom).

    The coherence of track 0 with each other track (up to 4) is estimated with
    :func:`roadsurf.estimate_coherence` (Welch, real part, NOT squared; shaded:
    the pointwise 95 % band) and drawn against the target coherence of the
    option the tracks were generated with (when known).

    Returns
    -------
    Figure
    """
    if fig is None:
        fig, _ = new_figure(2, 1, figsize=(7.0, 7.0))
        axes = fig.axes
    else:
        axes = fig.subplots(2, 1)
    for i in range(t.n_tracks):
        axes[0].plot(t.x, t.z[i] * 1e3, lw=0.6, label=f"y = {t.y[i]:g} m")
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("z (mm)")
    axes[0].legend(fontsize="small", ncol=min(t.n_tracks, 4))
    axes[0].set_title(f"{t.n_tracks} tracks, coherence: {t.coherence}", fontsize="medium")
    ax = axes[1]
    ax.set_xscale("log")
    if t.n_tracks >= 2 and t.nx >= 64:
        hi = None if t.psd is None else t.psd.n_max
        for j in range(1, min(t.n_tracks, 5)):
            e = t.estimate_coherence(0, j)
            sel = e.n >= 2 * e.n[0]
            if hi is not None:
                sel &= e.n <= hi
            color = f"C{(j - 1) % 10}"
            b = abs(float(t.y[j] - t.y[0]))
            ax.fill_between(e.n[sel], e.lower[sel], e.upper[sel], color=color, alpha=0.2, lw=0)
            ax.plot(e.n[sel], e.gamma[sel], lw=0.7, color=color, label=f"estimate, b = {b:g} m")
            nt = np.geomspace(e.n[sel].min(), e.n[sel].max(), 300) if sel.any() else None
            target = None if nt is None else t.target_coherence(nt, b)
            if target is not None:
                ax.plot(nt, target, "--", lw=1.2, color=color, label=f"target, b = {b:g} m")
        ax.legend(fontsize="small")
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.set_ylim(-1.05, 1.05)
    ax.set_xlabel("spatial frequency n (cycles/m)")
    ax.set_ylabel("coherence $\\gamma$ (not squared)")
    ax.grid(True, which="major", lw=0.3, alpha=0.6)
    return fig
