"""The one builder layer of both front doors: ``vbi run`` scenarios and ``vbi study`` files.

Both file formats name their models through this package, with the same key
names and the same rules (the backend registry, :func:`vbi_backends.get_backend`,
is another thing: it names solvers):

* :mod:`~vbi_backends.builders.tables`: bridge, vehicle, road-feature and
  speed-profile tables -> models (:func:`build_bridge`, :func:`build_vehicle`,
  :func:`build_bump`, :func:`build_speed_profile`), speeds (:func:`check_speed`)
  and the metrics a study task can report (:data:`METRICS`);
* :mod:`~vbi_backends.builders.roads`: road spectra (:func:`road_psd`),
  descriptions (:func:`road_coherence`), road files (:func:`read_road_file`),
  wheel paths (:func:`wheel_paths`) and measured left/right pairs
  (:func:`measured_road`, :func:`measured_lines`; the pair's statistics live in
  :mod:`roadsurf.measured`);
* :mod:`~vbi_backends.builders.identity`: digests of tables, vehicles, task
  functions and the files a definition reads (:func:`input_files`);
* :mod:`~vbi_backends.builders.paths`: paths named in a file resolve against
  that file's folder (:func:`resolve_path`), never against the working directory.

The builders import the models (bridges, vehicles, road features, motion) and roadsurf,
never the front doors (study, commands, scenario files) above them.
"""

from __future__ import annotations

from .identity import callable_identity, input_files, table_digest, vehicle_digest
from .paths import file_digest, resolve_path
from .roads import (
    DESCRIPTIONS,
    MEASURED_DESCRIPTIONS,
    MEASURED_PATH_TOLERANCE,
    ROAD_SPECTRUM_KEYS,
    inline_psd_file,
    is_fit_file,
    measured_lines,
    measured_road,
    read_measured,
    read_psd_file,
    read_road_file,
    road_coherence,
    road_psd,
    wheel_paths,
)
from .tables import (
    BRIDGE_TYPES,
    METRICS,
    MIN_SPEED,
    ROAD_FEATURE_TYPES,
    VEHICLE_TYPES,
    build_bridge,
    build_bump,
    build_speed_profile,
    build_vehicle,
    check_speed,
)

__all__ = [
    "BRIDGE_TYPES",
    "DESCRIPTIONS",
    "MEASURED_DESCRIPTIONS",
    "MEASURED_PATH_TOLERANCE",
    "METRICS",
    "MIN_SPEED",
    "ROAD_FEATURE_TYPES",
    "ROAD_SPECTRUM_KEYS",
    "VEHICLE_TYPES",
    "build_bridge",
    "build_bump",
    "build_speed_profile",
    "build_vehicle",
    "callable_identity",
    "check_speed",
    "file_digest",
    "inline_psd_file",
    "input_files",
    "is_fit_file",
    "measured_lines",
    "measured_road",
    "read_measured",
    "read_psd_file",
    "read_road_file",
    "resolve_path",
    "road_coherence",
    "road_psd",
    "table_digest",
    "vehicle_digest",
    "wheel_paths",
]
