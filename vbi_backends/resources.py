"""Resource guards: the step count and memory of a crossing, estimated before it runs.

A crossing stores, per time step, the wheel histories (position, road
elevation and slope, contact force and state: about 8 values per wheel), the
vehicle histories (displacement, velocity, acceleration: 3 per DOF) and the
bridge outputs (dynamic and quasi-static deflection and moment: 4 per output
section), all float64. :func:`estimate_crossing` multiplies that by the number of
steps (``ceil(duration / dt) + 1``), and :func:`check_crossing` refuses, with
one line naming the steps, the bytes and the limit, a crossing that would need
more than :func:`memory_limit`: by default half the memory available now,
configurable with the environment variable ``VBI_MEMORY_LIMIT``, read by
roadsurf's one parser :func:`roadsurf.checks.parse_memory_limit`: bytes, a
binary suffix ``K``, ``M``, ``G``, ``T`` (``VBI_MEMORY_LIMIT=8G`` = 8 GiB, as
always) or ``KiB``..``TiB``, an SI unit ``kB``..``TB`` (``500MB`` = 5e8 bytes),
or a share of the available memory (``80%``).

A generated road is ``length / dx`` points per track; :func:`check_road`
guards it the same way (roadsurf's FFT needs a few copies of it). A plate or
shell deck is estimated from its mesh before it is assembled
(:func:`check_deck`: the assembly peak per element-matrix entry and one sparse
factor, both measured).

The limits are separate (a crossing and a road are guarded against their own
variable); the parsing, the available-memory reader and the byte formatting
are roadsurf's.

:func:`roadsurf.lru.lru_lookup` is the one per-process cache policy of results that are
expensive to rebuild and large: least recently used first out, bounded in bytes (and
optionally in entries); roadsurf's conditional factors of 2D surface strips
(:func:`roadsurf.surface_strip`, the last 4, <= 256 MB) use it too. The caches of this
package, and why each exists:

- ``backends.factors``: the factors of the effective deck matrix by content
  (:data:`~vbi_backends.backends.factors.FACTOR_CACHE_BYTES`): every crossing of a study
  cell, and every sample, factorises the same matrix.
- ``bridges.base``: :meth:`~vbi_backends.bridges.base.Bridge.eigen` by the content of
  ``K``, ``M`` and ``k`` (16 results, :data:`~vbi_backends.bridges.base.EIGEN_CACHE_BYTES`):
  the default time step, Rayleigh damping and the modal basis ask for the same modes.
- ``backends.modal``: the reduced bridges of the modal backend.
- ``study.simulation``: generated roads (one per sample, reused by every cell).
- ``study.plan``: the crossing plans of a study (one per cell, reused by every sample;
  bounded in entries).
- Small ``functools.lru_cache`` tables of cheap immutable inputs (study bridges and
  vehicles by their table, tyre patches, coherence fits, measured road files, the code
  identity): bounded in entries only, each value small or shared with its caller.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

from roadsurf.checks import (
    MemoryLimitError,
    available_memory,
    check_positive,
    format_bytes,
    parse_memory_limit,
)
from roadsurf.lru import lru_lookup  # noqa: F401  (importable here as before; home: roadsurf)

__all__ = ["ENV_VAR", "CrossingEstimate", "DeckEstimate", "check_crossing", "check_deck",
           "check_road", "estimate_crossing", "estimate_deck", "memory_limit",
           "parse_bytes"]

#: Environment variable that sets the memory limit of one crossing (module docstring).
ENV_VAR = "VBI_MEMORY_LIMIT"
#: Default limit: this fraction of the memory available when the check runs.
DEFAULT_FRACTION = 0.5
#: float64 values stored per time step: per wheel, per vehicle DOF, per output section.
PER_WHEEL, PER_VEHICLE_DOF, PER_OUTPUT = 8, 3, 4
#: Copies of a generated road that roadsurf holds at once (profile, spectrum, work arrays).
ROAD_COPIES = 4


def parse_bytes(text: str) -> int:
    """``"8G"`` -> 8 GiB in bytes; plain numbers are bytes (module docstring for the units).

    Raises
    ------
    ValueError
        Naming ``VBI_MEMORY_LIMIT``: not a positive size in an accepted format.
    """
    return int(parse_memory_limit(text, ENV_VAR))


def memory_limit() -> int:
    """Bytes one crossing may use: ``$VBI_MEMORY_LIMIT``, else half the available memory."""
    env = os.environ.get(ENV_VAR)
    if env:
        return parse_bytes(env)
    return int(DEFAULT_FRACTION * available_memory())


@dataclass(frozen=True)
class CrossingEstimate:
    """What one crossing needs.

    Attributes
    ----------
    steps : int
        Time steps (``ceil(duration / dt) + 1``).
    dt, duration : float
        Time step and simulated time, s.
    values_per_step : int
        float64 values stored per step.
    bytes : int
        ``steps * values_per_step * 8``.
    """

    steps: int
    dt: float
    duration: float
    values_per_step: int
    bytes: int


def estimate_crossing(scenario: Any) -> CrossingEstimate:
    """Step count and memory of simulating ``scenario`` (see the module docstring).

    Uses the full vehicles of the passes (an upper bound for reduced backends)
    and :meth:`Scenario.time_step` (so a ``dt`` above its bound raises there).
    """
    dt, _ = scenario.time_step()
    duration = float(scenario.duration)
    steps = math.ceil(duration / dt - 1e-9) + 1
    n_wheels = sum(p.vehicle.n_wheels for p in scenario.passes)
    n_dof = sum(p.vehicle.n_dof for p in scenario.passes)
    n_out = len(scenario.output_points) + len(getattr(scenario.bridge, "midspans", (0.0,)))
    per_step = 1 + 2 * len(scenario.passes) + PER_WHEEL * n_wheels \
        + PER_VEHICLE_DOF * n_dof + PER_OUTPUT * n_out
    return CrossingEstimate(steps=steps, dt=float(dt), duration=duration,
                            values_per_step=per_step, bytes=steps * per_step * 8)


def check_crossing(scenario: Any, limit: int | None = None) -> CrossingEstimate:
    """Refuse a crossing that would need more memory than ``limit`` (bytes).

    Parameters
    ----------
    scenario : Scenario
    limit : int, optional
        Default :func:`memory_limit`.

    Raises
    ------
    ValueError
        One line: the steps, dt, duration, bytes needed and the limit.
    """
    est = estimate_crossing(scenario)
    lim = memory_limit() if limit is None else int(limit)
    if est.bytes > lim:
        raise ValueError(
            f"one crossing would need {est.steps:.3g} time steps (dt = {est.dt:.3g} s over "
            f"{est.duration:.3g} s) and {format_bytes(est.bytes)}; the limit is "
            f"{format_bytes(lim)} "
            f"(set {ENV_VAR}, default half the available memory): raise dt or the speed, "
            "or shorten the run")
    return est


def check_road(length: float, dx: float, n_tracks: int, limit: int | None = None) -> int:
    """Refuse a generated road of ``n_tracks`` x ``length / dx`` points that cannot fit.

    Returns the number of points per track.

    Raises
    ------
    ValueError
        One line: the points, bytes needed (``ROAD_COPIES`` float64 copies) and the limit.
    """
    points = math.ceil(check_positive("road length (m)", length)
                       / check_positive("road dx (m)", dx)) + 1
    need = ROAD_COPIES * 8 * points * max(int(n_tracks), 1)
    lim = memory_limit() if limit is None else int(limit)
    if need > lim:
        raise ValueError(f"the road would need {points:.3g} points x {n_tracks} track(s) "
                         f"({length:.4g} m at dx = {dx:g} m) and {format_bytes(need)}; the "
                         f"limit is {format_bytes(lim)} (set {ENV_VAR}, default half the "
                         "available memory)")
    return points


#: Peak memory of a deck's assembly per entry of its stacked element matrices (stiffness
#: and mass, their COO triplets, the CSR conversion, the free-DOF reduction), bytes: the
#: peak-RSS growth of building ``girder_bridge`` at meshes 60 x 24 and 120 x 48 was 102
#: and 116 B per entry with the eigen solve of its damping, a 120 x 48 slab 148 B; the
#: lower value 90 B (with the factor below) keeps the estimate under every measurement.
DECK_BYTES_PER_ENTRY = 90
#: Smallest stored share of the RCM band ``n (bw + 1)`` measured for a sparse factor of a
#: deck (PARDISO 0.14-0.58, SuperLU 0.32-0.99; benchmarks/RESULTS.md), and the bytes per
#: stored entry (value and index): a deck is factorised at least once (its eigen solve).
FACTOR_MIN_FILL, FACTOR_BYTES_PER_ENTRY = 0.14, 24


@dataclass(frozen=True)
class DeckEstimate:
    """What building (and factorising once) a structured deck needs.

    Attributes
    ----------
    n_dof : int
        DOFs of the mesh, before the supports are removed.
    half_bandwidth : int
        Half-bandwidth after RCM (``2 dofs_per_node (min(nx, ny) + 1)``).
    bytes : int
        Assembly peak (:data:`DECK_BYTES_PER_ENTRY` per element-matrix entry) plus one
        sparse factor (:data:`FACTOR_MIN_FILL` of the band).
    """

    n_dof: int
    half_bandwidth: int
    bytes: int


def estimate_deck(mesh: tuple[int, int], dofs_per_node: int) -> DeckEstimate:
    """Memory of a deck of ``mesh = (nx, ny)`` four-node elements with ``dofs_per_node``
    DOFs per node, from the mesh alone (see :data:`DECK_BYTES_PER_ENTRY`)."""
    nx, ny = (int(v) for v in mesh)
    d = 4 * int(dofs_per_node)
    n = int(dofs_per_node) * (nx + 1) * (ny + 1)
    bw = 2 * int(dofs_per_node) * (min(nx, ny) + 1)
    need = DECK_BYTES_PER_ENTRY * nx * ny * d * d \
        + FACTOR_MIN_FILL * FACTOR_BYTES_PER_ENTRY * n * (bw + 1)
    return DeckEstimate(n_dof=n, half_bandwidth=bw, bytes=int(need))


def check_deck(what: str, mesh: tuple[int, int], dofs_per_node: int,
               limit: int | None = None) -> DeckEstimate:
    """Refuse, before anything is assembled, a deck that cannot fit :func:`memory_limit`.

    Parameters
    ----------
    what : str
        The deck, e.g. ``"girder_deck"`` (quoted in the message).
    mesh : (int, int)
        Elements along and across.
    dofs_per_node : int
    limit : int, optional
        Bytes (default :func:`memory_limit`).

    Raises
    ------
    roadsurf.checks.MemoryLimitError
        A :class:`ValueError`: one line with the mesh, the DOFs, the estimate, the limit
        and the remedy (a coarser mesh).
    """
    est = estimate_deck(mesh, dofs_per_node)
    lim = memory_limit() if limit is None else int(limit)
    if est.bytes > lim:
        nx, ny = mesh
        raise MemoryLimitError(
            f"{what} mesh = ({nx}, {ny}) has {est.n_dof:,} DOFs and would need about "
            f"{format_bytes(est.bytes)} to assemble and factorise (half-bandwidth "
            f"{est.half_bandwidth}); the limit is {format_bytes(lim)} (set {ENV_VAR}, "
            f"default half the available memory): use a coarser mesh")
    return est
