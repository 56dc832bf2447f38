"""Backend registry: names -> :class:`~vbi_backends.backends.base.Backend` classes.

Sources, in order:

1. built-in backends, registered LAZILY by module path so that a backend whose
   module is missing or broken does not break the package: ``planar``,
   ``vertical`` (this package) and ``coupled-fem``, ``modal`` (the 3D deck
   backends); a lazy entry that cannot be imported is left out of
   :func:`backends` (the reason is logged at DEBUG level on the
   ``vbi_backends`` logger and shown by :func:`get_backend`);
2. third-party backends declared in the entry-point group ``vbi_backends``
   (``name = "package.module:BackendClass"`` in the plug-in's
   ``[project.entry-points.vbi_backends]``), loaded through
   :mod:`importlib.metadata`;
3. classes registered at run time with :func:`register`.

One rule for names: a name is taken once. An entry point named like a built-in
backend is ignored, with ONE warning per name and process (logged on the
``vbi_backends`` logger); :func:`register` refuses a name that is already taken
(built-in, plug-in or registered before) unless ``replace=True``.

:func:`simulate` takes a registered name or a Backend subclass.
"""

from __future__ import annotations

import importlib
import logging
from collections.abc import Sequence
from importlib import metadata
from typing import Any

from ..result import Result
from ..scenario import Scenario
from .base import Backend, SimulationOutput, UnknownOptionWarning

__all__ = [
    "ENTRY_POINT_GROUP",
    "Backend",
    "SimulationOutput",
    "UnknownOptionWarning",
    "backends",
    "get_backend",
    "register",
    "simulate",
    "simulate_batch",
    "unavailable",
]

ENTRY_POINT_GROUP = "vbi_backends"
_log = logging.getLogger("vbi_backends")

_BUILTIN: dict[str, str] = {
    "coupled-fem": "vbi_backends.backends.coupled_fem:CoupledFEMBackend",
    "modal": "vbi_backends.backends.modal:ModalBackend",
    "planar": "vbi_backends.backends.planar:PlanarBackend",
    "vertical": "vbi_backends.backends.vertical:VerticalBackend",
}
_RUNTIME: dict[str, type[Backend]] = {}
_FAILED: dict[str, str] = {}
_WARNED: set[str] = set()


def _load_path(path: str) -> type[Backend]:
    mod, _, attr = path.partition(":")
    obj = getattr(importlib.import_module(mod), attr)
    if not (isinstance(obj, type) and issubclass(obj, Backend)):
        raise TypeError(f"{path} is not a vbi_backends Backend subclass")
    return obj


def _entry_points() -> dict[str, Any]:
    try:
        eps = metadata.entry_points(group=ENTRY_POINT_GROUP)
    except TypeError:  # pragma: no cover (python < 3.10 API)
        eps = metadata.entry_points().get(ENTRY_POINT_GROUP, [])
    return {ep.name: ep for ep in eps}


def _candidates() -> dict[str, Any]:
    cands: dict[str, Any] = dict(_BUILTIN)
    for name, ep in _entry_points().items():
        if name in _BUILTIN:
            if name not in _WARNED:
                _WARNED.add(name)
                _log.warning("entry point %r (%s) ignored: the name is a built-in backend",
                             name, getattr(ep, "value", ep))
            continue
        cands[name] = ep
    cands.update(_RUNTIME)
    return cands


def _resolve(name: str, target: Any) -> type[Backend] | None:
    try:
        if isinstance(target, str):
            return _load_path(target)
        if isinstance(target, type):
            return target
        cls = target.load()
        if not (isinstance(cls, type) and issubclass(cls, Backend)):
            raise TypeError(f"entry point {target.value} is not a Backend subclass")
        return cls
    except Exception as e:  # a broken plug-in must not break the registry
        _FAILED[name] = f"{type(e).__name__}: {e}"
        _log.debug("backend %r not available: %s", name, _FAILED[name])
        return None


def backends() -> list[str]:
    """Names of the available backends (built-in, plug-ins, runtime), sorted."""
    return sorted(n for n, t in _candidates().items() if _resolve(n, t) is not None)


def unavailable() -> dict[str, str]:
    """Registered backends that cannot be loaded: ``{name: reason}`` (the import error).

    In registration order (built-in, plug-ins, runtime); empty when every
    registered backend loads.
    """
    return {n: _FAILED.get(n, "") for n, t in _candidates().items() if _resolve(n, t) is None}


def get_backend(name: str | type[Backend]) -> type[Backend]:
    """The Backend class for a registered name (or the class itself).

    Raises
    ------
    ValueError
        For an unknown name (the message lists the registered ones) or a
        backend that cannot be imported (with the reason).
    """
    if isinstance(name, type):
        if issubclass(name, Backend):
            return name
        raise ValueError(f"backend class must subclass vbi_backends.backends.Backend; "
                         f"got {name!r}")
    cands = _candidates()
    if name not in cands:
        raise ValueError(f"backend must be one of {backends()}; got {name!r}")
    cls = _resolve(name, cands[name])
    if cls is None:
        raise ValueError(f"backend {name!r} is registered but cannot be loaded "
                         f"({_FAILED.get(name)}); available: {backends()}")
    return cls


def register(name: str, cls: type[Backend], *, replace: bool = False) -> None:
    """Register a Backend class under ``name`` for this session.

    Parameters
    ----------
    name : str
        Registry name (non-empty).
    cls : type
        A :class:`Backend` subclass.
    replace : bool
        Allow replacing a name that is already taken (a built-in backend, a
        plug-in or an earlier registration). Registering the same class again
        under the same name is always accepted.

    Raises
    ------
    ValueError
        ``cls`` is not a Backend subclass, ``name`` is empty, or ``name`` is taken
        by another backend and ``replace`` is false.
    """
    if not (isinstance(cls, type) and issubclass(cls, Backend)):
        raise ValueError(f"cls must be a Backend subclass; got {cls!r}")
    if not isinstance(name, str) or not name:
        raise ValueError(f"name must be a non-empty string; got {name!r}")
    if not replace and _RUNTIME.get(name) is not cls:
        taken = ("a built-in backend" if name in _BUILTIN else
                 "registered" if name in _RUNTIME else
                 "a plug-in (entry point)" if name in _entry_points() else None)
        if taken is not None:
            raise ValueError(f"backend name {name!r} is already taken ({taken}); choose "
                             "another name or pass replace=True")
    _RUNTIME[name] = cls


def simulate(scenario: Scenario, backend: str | type[Backend] = "planar",
             **options: Any) -> Result:
    """Run ``scenario`` on ``backend`` (a registered name or a Backend class).

    Options the backend does not know raise an :class:`UnknownOptionWarning`.
    Before anything is allocated, a crossing that would need more memory than
    :func:`vbi_backends.resources.memory_limit` (``VBI_MEMORY_LIMIT``, default
    half the available memory) raises ``ValueError`` stating its step count and
    bytes (:func:`vbi_backends.resources.check_crossing`, run by :meth:`Backend.run`).
    """
    cls = get_backend(backend)
    return cls(**options).run(scenario)


def simulate_batch(scenarios: Sequence[Scenario], backend: str | type[Backend] = "planar",
                   **options: Any) -> list[Result]:
    """Run crossings that differ only in their road together (:func:`simulate` for each,
    in one call).

    Parameters
    ----------
    scenarios : sequence of Scenario
        ``k >= 1`` crossings of one cell: the same bridge object, passes (vehicles,
        speeds, lanes, starts) and time step; their roads (and bumps) may differ.
    backend : str or Backend subclass
        As :func:`simulate`.
    **options
        Backend options, as :func:`simulate`.

    Returns
    -------
    list of Result
        One per scenario, in order, equal to :func:`simulate` of each to round-off
        (:meth:`Backend.simulate_batch`: one factorisation and a block back-substitution
        per step on ``coupled-fem``, ``modal``, ``planar`` and ``vertical``, whose deck
        becomes one equivalent beam for the batch; a backend without a batched path
        loops).

    Raises
    ------
    ValueError
        A crossing over the memory limit (checked for each before anything runs, as
        :func:`simulate`), or scenarios that differ in more than their road.
    """
    cls = get_backend(backend)
    return cls(**options).simulate_batch(list(scenarios))
