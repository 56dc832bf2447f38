"""roadsurf: stochastic road surfaces for vehicle and vehicle-bridge dynamics.

ISO 8608 and other road spectra, 1D profiles, homogeneous isotropic 2D
surfaces, the semi-analytical cross-PSD and coherence between parallel wheel
tracks, closed-form coherence fits, and coherent wheel-track profiles.

Conventions: SI units; spatial frequency ``n`` in cycles/m; ``Gd(n)`` is the
one-sided displacement PSD in m^3; 2D spectra are two-sided in m^4; coherence
is NOT squared. See the README for the full list.

Note on names: the functions ``surface``, ``coherence``, ``tracks`` and ``iri`` share
their names with the subpackages or modules that hold them; the functions are
bound here after those are imported, so ``rs.surface(...)`` is always the
function and the subpackage ``roadsurf.surface`` is reached with
``import roadsurf.surface`` or ``from roadsurf.surface import ...`` (its modules
with ``from roadsurf.surface import fft``: ``import roadsurf.surface.fft as m``
looks ``fft`` up on the function and fails; the same holds for
``roadsurf.coherence``). The
layout (subpackages ``profiles``, ``surface``, ``coherence``, ``io``) is in the
README's architecture section.
"""

from __future__ import annotations

import importlib
from typing import Any

from . import _startup  # noqa: F401  first: Ctrl-C while a console script imports

__version__ = "0.1.0"

# --- public API (each line owned by the module it imports) -------------------
from . import checks, files, io  # io sits above the data types (roadsurf.files)
from .coherence import (
    CoherenceFit,
    coherence,
    coherence_models,
    cross_psd,
    estimate_coherence,
    fit_coherence,
)
from .io import read_road
from .iri import SegmentIRI, hri, iri, mri
from .isotropic import IsotropicSpectrum, isotropic_spectrum
from .measured import MeasuredRoad, analyse_measured
from .profiles import Profile, profile
from .psd import (
    ISO8608,
    ISO_BAND,
    ISO_CLASSES,
    ISO_N0,
    Classification,
    RoadPSD,
    TabulatedPSD,
    TwoSlopePSD,
    classify,
    estimate_psd,
    iso_class,
    iso_class_label,
    psd_from_dict,
)
from .surface import Surface, surface, surface_at
from .tracks import Tracks, surface_strip, tracks

_LAZY_MODULES = ("plot", "cli", "clitools")


def __getattr__(name: str) -> Any:
    if name in _LAZY_MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module 'roadsurf' has no attribute {name!r}")


__all__ = [
    "ISO8608",
    "ISO_BAND",
    "ISO_CLASSES",
    "ISO_N0",
    "Classification",
    "CoherenceFit",
    "IsotropicSpectrum",
    "Profile",
    "RoadPSD",
    "Surface",
    "TabulatedPSD",
    "Tracks",
    "TwoSlopePSD",
    "checks",
    "classify",
    "coherence",
    "coherence_models",
    "cross_psd",
    "estimate_coherence",
    "estimate_psd",
    "files",
    "fit_coherence",
    "io",
    "iso_class",
    "iso_class_label",
    "isotropic_spectrum",
    "profile",
    "psd_from_dict",
    "read_road",
    "surface",
    "surface_at",
    "surface_strip",
    "tracks",
]
__all__ += ["SegmentIRI", "hri", "iri", "mri"]
__all__ += ["MeasuredRoad", "analyse_measured"]
