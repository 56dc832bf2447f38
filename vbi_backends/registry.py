"""Compatibility face of the builder layer: its home is :mod:`vbi_backends.builders`.

Re-exports the builders' public names (bridges, vehicles, road features, speed
profiles, spectra, road descriptions and files, measured pairs, digests), the
measured-pair statistics of :mod:`roadsurf.measured` (:class:`MeasuredRoad`,
:func:`analyse_measured`, :func:`measured_psd`), and the length of a generated
road (:func:`road_length`, :data:`ROAD_MARGIN`; their home is :mod:`vbi_backends.plan`).
"""

from __future__ import annotations

from roadsurf.measured import MeasuredRoad, analyse_measured, measured_psd

from . import builders
from .builders import *  # noqa: F403  (this module is the builders' compatibility face)
from .plan import ROAD_MARGIN, road_length  # their home: vbi_backends.plan

__all__ = ["ROAD_MARGIN", "MeasuredRoad", "analyse_measured", "measured_psd", "road_length"]
__all__ += builders.__all__
