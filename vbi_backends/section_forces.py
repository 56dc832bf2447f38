"""Section forces of a run as named arrays: what ``vbi run --forces`` writes and what a
study's ``[outputs] elements`` records.

Two kinds of bridge have section forces beyond the recorded bending moment:

* an imported bridge (:func:`~vbi_backends.bridges.from_opensees`,
  :func:`~vbi_backends.bridges.from_ospgrillage`): the force response of its elements in
  OpenSees' own components and signs (:meth:`~vbi_backends.Result.element_forces`; a
  beam's ``localForce`` is ``N, Vy, Vz, T, My, Mz`` at node i then node j, N and N m) and
  the support reactions (:meth:`~vbi_backends.Result.support_reactions`);
* a girder deck (:func:`~vbi_backends.bridges.girder_deck`, ``girder_bridge``): the moment
  of each girder's strip at one section (:meth:`~vbi_backends.Result.girder_moment`).

:func:`element_moment_peak` reduces a beam's ``localForce`` history to one number, the
"girder moment" of a study's metric table: the largest absolute bending moment
(``My`` or ``Mz``, at either end) over the crossing, N m. Between its ends a beam without
element load has a linear moment, so the end moments bound it.

Both backends that keep the bridge state give these outputs: ``coupled-fem`` with the DOF
history (``store_dofs=True``) and ``modal`` (modal coordinates plus the static correction
of the dropped modes, which needs the scenario that was run).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["FORCE_BACKENDS", "MOMENT_COMPONENTS", "check_elements", "element_moment",
           "element_moment_peak",
           "has_section_forces", "peaks", "section_forces"]

#: Backends whose results keep the bridge state that section forces are recovered from.
FORCE_BACKENDS = ("coupled-fem", "modal")

#: Columns of a beam's ``localForce`` (12 components) that are bending moments
#: (``My``, ``Mz`` at node i, then at node j).
MOMENT_COMPONENTS = (4, 5, 10, 11)


def _imported(bridge: Any) -> bool:
    return hasattr(bridge, "element_force_rows")


def _girders(bridge: Any) -> bool:
    return (hasattr(bridge, "girder_moment_interpolation")
            and getattr(bridge, "girder_moment_rows", None) is not None
            and np.size(getattr(bridge, "girder_y", ())) > 0)


def has_section_forces(bridge: Any) -> bool:
    """Whether ``bridge`` (the one given to the Scenario) has section forces: an imported
    OpenSees / ospgrillage bridge or a girder deck."""
    return _imported(bridge) or _girders(bridge)


def check_elements(bridge: Any, elements: Sequence[int], where: str = "elements"
                   ) -> list[int]:
    """The element tags ``elements`` as ints, each one with recorded force rows.

    Raises
    ------
    ValueError
        ``bridge`` is not imported, or a tag has no recorded force response (naming
        ``where``, the tag and the first recorded tags).
    """
    if not _imported(bridge):
        raise ValueError(f"{where}: element forces need an imported bridge (type = "
                         f"'opensees' or 'ospgrillage'); got {getattr(bridge, 'name', bridge)!r}")
    known = set(bridge.force_elements)
    tags = []
    for e in elements:
        if isinstance(e, bool) or not isinstance(e, (int, np.integer)) or int(e) not in known:
            raise ValueError(f"{where}: element {e!r} has no recorded force response; "
                             f"recorded: {sorted(known)[:10]}"
                             f"{' ...' if len(known) > 10 else ''}")
        tags.append(int(e))
    return tags


def element_moment_peak(forces: np.ndarray, response: str) -> float:
    """Largest absolute end bending moment (N m) of a beam's ``localForce`` history.

    Parameters
    ----------
    forces : ndarray, shape (nt, 12)
        :meth:`~vbi_backends.Result.element_forces` of a beam.
    response : str
        The recorded response name (``element_force_rows(tag)[1]``).

    Raises
    ------
    ValueError
        Not a beam's 12-component ``localForce``.
    """
    f = np.asarray(forces, dtype=float)
    if response != "localForce" or f.ndim != 2 or f.shape[1] != 12:
        raise ValueError(f"a girder moment needs a beam's 12-component localForce; got "
                         f"{response!r} with shape {f.shape}")
    return float(np.max(np.abs(f[:, list(MOMENT_COMPONENTS)]), initial=0.0))


def element_moment(res: Any, scenario: Any, tag: int) -> float:
    """:func:`element_moment_peak` of element ``tag`` of the run ``res`` of ``scenario``
    (an imported bridge), N m."""
    br = scenario.bridge
    check_elements(br, [tag], "elements")
    return element_moment_peak(res.element_forces(tag, scenario=scenario),
                               br.element_force_rows(tag)[1])


def section_forces(res: Any, scenario: Any, elements: Sequence[int] | None = None,
                   section: float | None = None) -> dict[str, np.ndarray]:
    """Section-force histories of a run, as named arrays (the ``vbi run --forces`` file).

    Parameters
    ----------
    res : Result
        From ``simulate`` on ``coupled-fem`` (``store_dofs=True``) or ``modal``.
    scenario : Scenario
        The scenario that was run.
    elements : sequence of int, optional
        Imported bridges: element tags (default: every element with recorded forces).
    section : float, optional
        Girder decks: the section ``x`` (m, bridge coordinates) of the girder moments;
        default the first recorded moment section (the first midspan).

    Returns
    -------
    dict
        Always ``t`` (nt,), s. Imported bridges: ``element_tags`` (n_el,),
        ``element_force@<tag>`` (nt, k) and ``element_response@<tag>`` (its OpenSees
        response name), ``reaction_dofs`` (n_r, 2) node tag and DOF (1-based),
        ``reactions`` (nt, n_r), N or N m. Girder decks: ``section_x`` (m),
        ``girder_y`` (n_g,), m, ``girder_moment`` (nt, n_g), N m, sagging positive.

    Raises
    ------
    ValueError
        A bridge without section forces, an unknown element, a result without the
        bridge state.
    """
    br = scenario.bridge
    out: dict[str, np.ndarray] = {"t": np.asarray(res.t)}
    if _imported(br):
        tags = (list(br.force_elements) if elements is None
                else check_elements(br, elements, "elements"))
        out["element_tags"] = np.asarray(tags, dtype=np.int64)
        for tag in tags:
            out[f"element_force@{tag}"] = res.element_forces(tag, scenario=scenario)
            out[f"element_response@{tag}"] = np.asarray(br.element_force_rows(tag)[1])
        out["reaction_dofs"] = np.asarray(br.reaction_dofs, dtype=np.int64)
        out["reactions"] = res.support_reactions(scenario)
    elif _girders(br):
        if elements:
            raise ValueError("elements: element tags need an imported bridge; this is a "
                             f"girder deck ({br.name!r}): use section=")
        x = float(section if section is not None
                  else (res.moment_x[0] if len(res.moment_x) else 0.5 * br.length))
        out["section_x"] = np.asarray(x)
        out["girder_y"] = np.asarray(br.girder_y, dtype=float)
        out["girder_moment"] = res.girder_moment(x, scenario=scenario)
    else:
        raise ValueError(f"section forces need an imported bridge (opensees / ospgrillage) "
                         f"or a girder deck; got {getattr(br, 'name', br)!r}")
    return out


def peaks(forces: dict[str, np.ndarray]) -> dict[str, Any]:
    """JSON-ready peaks of :func:`section_forces`: ``max_element_moment`` per beam tag
    (:func:`element_moment_peak`, N m) or ``max_girder_moment`` per girder (the largest
    sagging moment, N m)."""
    out: dict[str, Any] = {}
    if "element_tags" in forces:
        mom = {}
        for tag in forces["element_tags"]:
            f, resp = forces[f"element_force@{tag}"], str(forces[f"element_response@{tag}"])
            if resp == "localForce" and f.shape[1] == 12:
                mom[str(int(tag))] = element_moment_peak(f, resp)
        out["max_element_moment"] = mom
    if "girder_moment" in forces:
        out["section_x"] = float(forces["section_x"])
        out["max_girder_moment"] = [float(v) for v in forces["girder_moment"].max(axis=0)]
    return out
