"""Fatigue at a section: stress-range histories, rainflow counting, S-N curves, Miner damage.

The chain is ``moment history -> stress history -> rainflow cycles -> damage``::

    from vbi_backends import fatigue
    s = fatigue.stress_history(res.bending_moment(12.5), section_modulus=0.35)   # Pa
    cyc = fatigue.rainflow(s)                      # ranges (Pa), means (Pa), counts
    curve = fatigue.eurocode_curve(71)             # EN 1993-1-9 detail category 71
    d = curve.damage(cyc.ranges, cyc.counts)       # Palmgren-Miner sum
    ds_e = curve.equivalent_range(d)               # damage-equivalent range at 2e6 cycles

Stress ranges are in Pa everywhere (detail categories are named in MPa, as in the
code, and converted on construction). :func:`rainflow` is ASTM E1049-85 5.4.4 three-point
counting through the optional PyPI package ``rainflow`` (extra ``fatigue``);
:class:`SNCurve` is a piecewise power law continuous at its knees with an optional cut-off
(:func:`eurocode_curve`: EN 1993-1-9 Figure 7.1, :func:`eurocode_shear_curve`: Figure 7.2);
:func:`damage_equivalent_daf` is ``(D_dyn / D_static)^(1/m)``, the simulated counterpart of
``phi_fat`` of EN 1991-2 Annex B (:func:`vbi_backends.codes.eurocode_phi_fat`).

The formulas, the code clauses and the verification: docs/outputs.md, section "Fatigue".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roadsurf.checks import check_in, check_range

__all__ = [
    "EUROCODE_DETAIL_CATEGORIES",
    "EUROCODE_SHEAR_CATEGORIES",
    "Cycles",
    "SNCurve",
    "damage_equivalent_daf",
    "equivalent_range",
    "eurocode_curve",
    "eurocode_shear_curve",
    "miner_damage",
    "rainflow",
    "stress_history",
]

#: Detail categories of EN 1993-1-9 Tables 8.1-8.10 (direct stress), MPa.
EUROCODE_DETAIL_CATEGORIES = (160, 140, 125, 112, 100, 90, 80, 71, 63, 56, 50, 45, 40, 36)
#: Shear-stress detail categories of EN 1993-1-9 (Figure 7.2), MPa.
EUROCODE_SHEAR_CATEGORIES = (100, 80)


def _positive(name: str, value: float, allow_inf: bool = False) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number; got {value!r}") from None
    if not (v > 0 and (allow_inf or math.isfinite(v))):
        raise ValueError(f"{name} must be a positive finite number; got {value!r}")
    return v


def _ranges_counts(ranges, counts) -> tuple[np.ndarray, np.ndarray]:
    r = np.atleast_1d(np.asarray(ranges, dtype=float))
    c = np.ones_like(r) if counts is None else np.atleast_1d(np.asarray(counts, dtype=float))
    if r.ndim != 1 or r.shape != c.shape:
        raise ValueError(f"ranges and counts must be 1D arrays of the same length; got shapes "
                         f"{r.shape} and {c.shape}")
    if np.any(~np.isfinite(r)) or np.any(r < 0):
        raise ValueError("ranges must be finite and >= 0 (Pa)")
    if np.any(~np.isfinite(c)) or np.any(c < 0):
        raise ValueError("counts must be finite and >= 0")
    return r, c


# ---- stress history ------------------------------------------------------------------------
def stress_history(moment: np.ndarray, section_modulus: float | None = None,
                   stress_factor: float | None = None) -> np.ndarray:
    """Stress history at a fibre of a section from its bending-moment history.

    ``sigma(t) = M(t) / W`` or ``sigma(t) = k M(t)``. With the toolkit's sign
    convention (sagging moment positive) and ``W`` the elastic section modulus
    of the bottom fibre, positive stress is tension in the bottom flange. The
    simulated moment is the live-load moment from the static equilibrium under
    self-weight, so the stress is the live-load stress; ranges (all that the
    S-N curves need) do not depend on the dead-load offset.

    Parameters
    ----------
    moment : ndarray, shape (nt,)
        Bending moment, N m (e.g. ``Result.bending_moment(x)``).
    section_modulus : float, optional
        Elastic section modulus ``W = I / z`` of the fibre, m^3.
    stress_factor : float, optional
        Stress per unit moment, Pa / (N m) = 1/m^3 (e.g. a composite section's
        ``z / I_transformed``, or a measured strain-to-moment calibration times E).
        Give exactly one of ``section_modulus`` and ``stress_factor``; a negative
        factor (a top fibre) is allowed.

    Returns
    -------
    ndarray, shape (nt,)
        Stress, Pa.
    """
    if (section_modulus is None) == (stress_factor is None):
        raise ValueError("give exactly one of section_modulus (m^3) and stress_factor "
                         f"(1/m^3); got section_modulus={section_modulus!r}, "
                         f"stress_factor={stress_factor!r}")
    m = np.asarray(moment, dtype=float)
    if m.ndim != 1 or not np.all(np.isfinite(m)):
        raise ValueError(f"moment must be a finite 1D history (N m); got shape {m.shape}")
    if section_modulus is not None:
        return m / _positive("section_modulus", section_modulus)
    try:
        k = float(stress_factor)
    except (TypeError, ValueError):
        raise ValueError(f"stress_factor must be a number (1/m^3); got {stress_factor!r}"
                         ) from None
    if not (math.isfinite(k) and k != 0):
        raise ValueError(f"stress_factor must be finite and non-zero (1/m^3); got {k!r}")
    return k * m


# ---- rainflow --------------------------------------------------------------------------------
@dataclass(frozen=True)
class Cycles:
    """Rainflow-counted cycles (ASTM E1049-85), one entry per counted (half) cycle.

    Attributes
    ----------
    ranges : ndarray, shape (n,)
        Cycle ranges (peak - valley), units of the input (Pa for stress).
    means : ndarray, shape (n,)
        Cycle means.
    counts : ndarray, shape (n,)
        1.0 for a full cycle, 0.5 for a half cycle.
    """

    ranges: np.ndarray
    means: np.ndarray
    counts: np.ndarray

    @property
    def total(self) -> float:
        """Number of cycles (half cycles count 0.5)."""
        return float(np.sum(self.counts))

    def histogram(self, bins: int | Sequence[float] = 20) -> tuple[np.ndarray, np.ndarray]:
        """Cycle counts per range bin: ``(edges (nb + 1,), counts (nb,))``."""
        counts, edges = np.histogram(self.ranges, bins=bins, weights=self.counts)
        return edges, counts


def _rainflow_module():
    try:
        import rainflow as rf
    except ImportError:
        raise ImportError("rainflow counting needs the optional package 'rainflow' "
                          "(pip install 'roadsurf-vbi[fatigue]')") from None
    return rf


def rainflow(series: np.ndarray) -> Cycles:
    """Rainflow-count a load or stress history (ASTM E1049-85, 5.4.4).

    Parameters
    ----------
    series : ndarray, shape (nt,)
        The history (any units; Pa for stress). Turning points are extracted
        first; the residue is counted as half cycles.

    Returns
    -------
    Cycles
        Empty arrays for a constant history (zero-range cycles are dropped).
    """
    y = np.asarray(series, dtype=float)
    if y.ndim != 1 or not np.all(np.isfinite(y)):
        raise ValueError(f"series must be a finite 1D history; got shape {y.shape}")
    rf = _rainflow_module()
    rows = np.array([c[:3] for c in rf.extract_cycles(y)], dtype=float).reshape(-1, 3)
    rows = rows[rows[:, 0] > 0]          # a constant history gives one zero-range half cycle
    return Cycles(ranges=rows[:, 0], means=rows[:, 1], counts=rows[:, 2])


# ---- S-N curves ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SNCurve:
    """Piecewise power-law S-N curve ``N(dS) = N_ref (dS_ref / dS)^m_k``, continuous at its
    knees, with an optional cut-off range below which a cycle does no damage.

    Attributes
    ----------
    reference_range : float
        ``dS_ref``, Pa: the range that gives ``reference_cycles`` on the first
        segment (for Eurocode curves the detail category ``dS_C / gamma_Mf``).
    reference_cycles : float
        ``N_ref`` (2e6 for Eurocode curves).
    slopes : tuple of float
        Inverse slopes ``m_k`` of the segments, from high to low range.
    knees : tuple of float
        Cycle numbers where the slope changes (``len(slopes) - 1`` of them,
        increasing, beyond ``reference_cycles``).
    cutoff_cycles : float
        Cycle number of the cut-off limit; ranges below ``N^-1(cutoff_cycles)``
        do no damage (``inf``: no cut-off, the last slope continues).
    name : str
    """

    reference_range: float
    reference_cycles: float = 2e6
    slopes: tuple[float, ...] = (3.0,)
    knees: tuple[float, ...] = ()
    cutoff_cycles: float = math.inf
    name: str = ""

    def __post_init__(self) -> None:
        _positive("reference_range", self.reference_range)
        _positive("reference_cycles", self.reference_cycles)
        slopes = tuple(_positive("slopes", m) for m in np.atleast_1d(self.slopes))
        knees = tuple(_positive("knees", k) for k in np.atleast_1d(self.knees))
        if not slopes or len(knees) != len(slopes) - 1:
            raise ValueError(f"knees must have len(slopes) - 1 = {len(slopes) - 1} entries; "
                             f"got slopes={slopes}, knees={knees}")
        if any(b <= a for a, b in zip((self.reference_cycles, *knees), knees)):
            raise ValueError(f"knees must increase and exceed reference_cycles = "
                             f"{self.reference_cycles:g}; got {knees}")
        cut = _positive("cutoff_cycles", self.cutoff_cycles, allow_inf=True)
        if knees and cut <= knees[-1]:
            raise ValueError(f"cutoff_cycles must exceed the last knee {knees[-1]:g}; "
                             f"got {cut:g}")
        object.__setattr__(self, "slopes", slopes)
        object.__setattr__(self, "knees", knees)
        object.__setattr__(self, "cutoff_cycles", cut)

    # -- construction --
    @classmethod
    def single_slope(cls, m: float, reference_range: float, reference_cycles: float = 2e6,
                     cutoff_cycles: float = math.inf, name: str = "") -> SNCurve:
        """``dS^m N = dS_ref^m N_ref``, optionally cut off at ``cutoff_cycles``."""
        return cls(reference_range, reference_cycles, (m,), (), cutoff_cycles, name)

    @classmethod
    def double_slope(cls, m1: float, m2: float, reference_range: float, knee_cycles: float,
                     reference_cycles: float = 2e6, cutoff_cycles: float = math.inf,
                     name: str = "") -> SNCurve:
        """Slope ``m1`` down to ``knee_cycles``, then ``m2`` (continuous at the knee)."""
        return cls(reference_range, reference_cycles, (m1, m2), (knee_cycles,),
                   cutoff_cycles, name)

    # -- evaluation --
    def _segments(self) -> list[tuple[float, float, float]]:
        """``(N_start, dS_start, m)`` of each segment (N_start of the first = N_ref)."""
        out = [(self.reference_cycles, self.reference_range, self.slopes[0])]
        for knee, m in zip(self.knees, self.slopes[1:]):
            n0, s0, m0 = out[-1]
            out.append((knee, s0 * (n0 / knee) ** (1 / m0), m))
        return out

    def range_at(self, cycles: float | np.ndarray) -> np.ndarray:
        """Inverse curve: the range ``dS`` (Pa) with ``N(dS) = cycles`` (ignores the
        cut-off; below the first knee the first slope is extrapolated)."""
        n = np.asarray(cycles, dtype=float)
        segs = self._segments()
        out = np.empty_like(n)
        for k, (n0, s0, m) in enumerate(segs):
            sel = n >= n0 if k else np.ones(n.shape, bool)
            out = np.where(sel, s0 * (n0 / np.where(n > 0, n, 1.0)) ** (1 / m), out)
        return out

    @property
    def cutoff_range(self) -> float:
        """Cut-off limit ``dS_L``, Pa (0 without cut-off)."""
        return 0.0 if math.isinf(self.cutoff_cycles) else float(self.range_at(self.cutoff_cycles))

    def cycles_to_failure(self, ranges: float | np.ndarray) -> np.ndarray:
        """``N(dS)``: endurance at each range (Pa); ``inf`` at or below the cut-off
        and for zero ranges."""
        r = np.asarray(ranges, dtype=float)
        safe = np.where(r > 0, r, 1.0)
        out = np.full(r.shape, np.inf)
        for k, (n0, s0, m) in enumerate(self._segments()):
            # segment k (k >= 1) starts at its knee range s0 and covers every range below it
            sel = (r <= s0) if k else np.ones(r.shape, bool)
            out = np.where(sel, n0 * (s0 / safe) ** m, out)
        return np.where(r > self.cutoff_range, out, np.inf)

    def damage(self, ranges: np.ndarray, counts: np.ndarray | None = None) -> float:
        """Palmgren-Miner damage ``sum n_i / N(dS_i)`` of cycles (ranges in Pa)."""
        r, c = _ranges_counts(ranges, counts)
        return float(np.sum(c / self.cycles_to_failure(r)))

    def equivalent_range(self, damage: float, cycles: float | None = None) -> float:
        """Damage-equivalent constant-amplitude range, Pa: ``cycles`` cycles of it do
        ``damage`` (default ``cycles`` = ``reference_cycles``, i.e. ``dS_E,2``)."""
        n_ref = self.reference_cycles if cycles is None else _positive("cycles", cycles)
        d = float(damage)
        if not (d >= 0 and math.isfinite(d)):
            raise ValueError(f"damage must be finite and >= 0; got {damage!r}")
        return 0.0 if d == 0 else float(self.range_at(n_ref / d))


def eurocode_curve(detail_category: float, gamma_mf: float = 1.0) -> SNCurve:
    """EN 1993-1-9 S-N curve for direct stress ranges (7.1, Figure 7.1).

    Parameters
    ----------
    detail_category : float
        ``dS_C``, MPa, at 2e6 cycles: one of the categories of EN 1993-1-9
        (:data:`EUROCODE_DETAIL_CATEGORIES`); another value is refused (a
        user-defined detail is an :class:`SNCurve` of its own).
    gamma_mf : float
        Partial factor for fatigue strength ``gamma_Mf`` (Table 3.1: 1.0 - 1.35).

    Raises
    ------
    ValueError
        A category that EN 1993-1-9 does not define, or ``gamma_mf`` outside
        [1.0, 1.35].

    Returns
    -------
    SNCurve
        Slopes m = 3 to 5e6 cycles, m = 5 to 1e8 cycles, cut-off at 1e8.
    """
    check_in("detail_category (MPa, EN 1993-1-9)", detail_category,
             EUROCODE_DETAIL_CATEGORIES)
    dsc = _positive("detail_category", detail_category) * 1e6
    g = check_range("gamma_mf (EN 1993-1-9 Table 3.1)", gamma_mf, 1.0, 1.35)
    return SNCurve(dsc / g, 2e6, (3.0, 5.0), (5e6,), 1e8,
                   name=f"EN 1993-1-9 detail {detail_category:g}, gamma_Mf = {g:g}")


def eurocode_shear_curve(detail_category: float, gamma_mf: float = 1.0) -> SNCurve:
    """EN 1993-1-9 S-N curve for shear stress ranges (7.1, Figure 7.2): m = 5 from
    ``dtau_C`` (MPa, at 2e6 cycles; tabulated 100 and 80) to the cut-off at 1e8 cycles;
    ``gamma_mf`` as in :func:`eurocode_curve`; another category is refused."""
    check_in("detail_category (MPa, EN 1993-1-9 shear)", detail_category,
             EUROCODE_SHEAR_CATEGORIES)
    base = eurocode_curve(detail_category, gamma_mf)
    return SNCurve.single_slope(5.0, base.reference_range, 2e6, 1e8,
                                name=f"EN 1993-1-9 shear detail {detail_category:g}, "
                                     f"gamma_Mf = {gamma_mf:g}")


# ---- spectra ---------------------------------------------------------------------------------
def miner_damage(cycles: Cycles, curve: SNCurve) -> float:
    """Palmgren-Miner damage of rainflow-counted cycles on ``curve``."""
    return curve.damage(cycles.ranges, cycles.counts)


def equivalent_range(ranges: np.ndarray, counts: np.ndarray | None = None, m: float = 3.0,
                     cycles: float = 2e6) -> float:
    """Single-slope equivalent constant-amplitude range ``(sum n_i dS_i^m / cycles)^(1/m)``,
    units of ``ranges``."""
    r, c = _ranges_counts(ranges, counts)
    m = _positive("m", m)
    n = _positive("cycles", cycles)
    return float((np.sum(c * r**m) / n) ** (1 / m))


def damage_equivalent_daf(dynamic: np.ndarray, static: np.ndarray, m: float = 3.0) -> float:
    """Damage-equivalent dynamic amplification ``(sum n dS_dyn^m / sum n dS_sta^m)^(1/m)``.

    Parameters
    ----------
    dynamic, static : ndarray, shape (nt,)
        Dynamic and quasi-static histories of the same quantity (moment or stress;
        e.g. ``Result.bending_moment(x)`` and ``Result.bending_moment(x, static=True)``),
        each rainflow-counted (:func:`rainflow`).
    m : float
        S-N slope (3 for the EN 1993-1-9 curves above 5e6 cycles).

    Returns
    -------
    float
        1 when the dynamic history has the static ranges; compare with ``phi_fat``.
    """
    m = _positive("m", m)
    cd, cs = rainflow(dynamic), rainflow(static)
    ref = np.sum(cs.counts * cs.ranges**m)
    if ref == 0:
        raise ValueError("static must vary (its rainflow ranges are all zero)")
    return float((np.sum(cd.counts * cd.ranges**m) / ref) ** (1 / m))
