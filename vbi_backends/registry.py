"""Compatibility face of the builder layer: its home is :mod:`vbi_backends.builders`.

Re-exports the builders' public names (bridges, vehicles, road features, speed
profiles, spectra, road descriptions and files, measured pairs, digests), the
measured-pair statistics of :mod:`roadsurf.measured` (:class:`MeasuredRoad`,
:func:`analyse_measured`, :func:`measured_psd`), and the length of a generated
road (:func:`road_length`, :data:`ROAD_MARGIN`).
"""

from __future__ import annotations

from collections.abc import Sequence

from roadsurf.measured import MeasuredRoad, analyse_measured, measured_psd

from . import builders
from .builders import *  # noqa: F403  (this module is the builders' compatibility face)

__all__ = ["ROAD_MARGIN", "MeasuredRoad", "analyse_measured", "measured_psd", "road_length"]
__all__ += builders.__all__

#: Road length beyond the lead vehicle's front axle at the end of the run, m.
ROAD_MARGIN = 2.0


def road_length(deck_end: float, placements: Sequence[tuple[float, float, float]],
                extra_time: float = 0.0) -> float:
    """Length of a generated road, m: to the lead front axle at the end of the run + margin.

    The run ends ``extra_time`` after the rearmost wheel of the last vehicle
    leaves the deck (road x = ``deck_end``).

    Parameters
    ----------
    deck_end : float
        Road coordinate of the end of the deck, m (``approach + bridge length``).
    placements : sequence of (length, start, speed)
        Per vehicle: its length (m), the road x of its rearmost wheel at t = 0 (m)
        and its speed (m/s). With one common speed and no ``extra_time`` the
        length does not depend on the speed:
        ``deck_end + max(start + length) - min(start) + ROAD_MARGIN``.
    extra_time : float
        Simulated time after the last wheel leaves the deck, s.
    """
    speeds = {float(v) for _, _, v in placements}
    if len(speeds) == 1 and extra_time == 0.0:
        front = max(s + L for L, s, _ in placements) - min(s for _, s, _ in placements)
        return deck_end + front + ROAD_MARGIN
    t_end = max((deck_end - s) / v for _, s, v in placements) + extra_time
    return max(s + L + v * t_end for L, s, v in placements) + ROAD_MARGIN
