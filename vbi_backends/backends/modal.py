"""The ``modal`` backend: the deck replaced by its lowest natural modes.

The classic literature method (e.g. Yang & Yau; Henchi et al.): the bridge
displacement is ``u = Phi q`` with the ``k`` lowest mass-normalised modes
``Phi`` (shift-invert Lanczos on the full model, once per bridge), so the
bridge equations become ``q'' + Cq q' + diag(omega^2) q = Phi^T f``. The
reduced model is wrapped as a :class:`ModalBridge` (``M = I``,
``K = diag(omega^2)``, ``C = Phi^T C Phi`` or modal damping ratios, deck rows
``N(x, y) Phi``), so it runs on EXACTLY the same coupled time integrator as
``coupled-fem`` (:mod:`vbi_backends.backends._solver`): unilateral tyre
contact with lift-off, penalty contact, several vehicles and lanes.

Options
-------
``n_modes`` (int, default 20) or ``f_max`` (Hz, default None): keep the
``n_modes`` lowest modes, or every mode up to ``f_max`` (then ``n_modes`` is
ignored); ``modal_damping`` (None: project the bridge's ``C``; a float or an
array of ratios: diagonal ``2 zeta omega``); plus every ``coupled-fem``
option (``penalty``, ``beta``, ``gamma``, ``alpha``, ...).

Limitation
----------
LINEAR deck only: the modes are those of the linear bridge; the truncation
drops the quasi-static contribution of the higher modes (local deflection
under the wheels; a few % on short-span decks with few modes: check with
more modes or against ``coupled-fem``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp

from ..bridges.base import Bridge
from ..scenario import Scenario
from .base import SimulationOutput
from .coupled_fem import CoupledFEMBackend, check_mesh

__all__ = ["ModalBackend", "ModalBridge"]


@dataclass(eq=False)
class ModalBridge(Bridge):
    """A bridge reduced to ``k`` of its modes (see the module docstring).

    Attributes
    ----------
    parent : Bridge
        The full model.
    shapes : ndarray, shape (parent.n_dof, k)
        Mass-normalised mode shapes ``Phi``.
    frequencies : ndarray, shape (k,)
        Natural frequencies, Hz.
    """

    parent: Bridge | None = None
    shapes: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @classmethod
    def from_bridge(cls, bridge: Bridge, n_modes: int | None = 20, f_max: float | None = None,
                    modal_damping: float | np.ndarray | None = None) -> ModalBridge:
        """Reduce ``bridge`` to its lowest modes.

        Parameters
        ----------
        bridge : Bridge
        n_modes : int, optional
            Number of modes (capped at ``bridge.n_dof``); ignored when ``f_max``
            is given.
        f_max : float, optional
            Frequency cut-off, Hz: every mode with ``f <= f_max``.
        modal_damping : float or array_like, optional
            Modal damping ratio(s); default: project ``bridge.C``.

        Raises
        ------
        ValueError
            Bad ``n_modes`` / ``f_max`` / ``modal_damping`` (named), or no mode
            below ``f_max``.
        """
        if not isinstance(bridge, Bridge):
            raise ValueError(f"bridge must be a Bridge; got {type(bridge).__name__}")
        n = bridge.n_dof
        if f_max is not None:
            fm = float(f_max)
            if not (math.isfinite(fm) and fm > 0):
                raise ValueError(f"f_max must be a positive frequency (Hz); got {f_max!r}")
            k = min(20, n)
            while True:
                f, phi = bridge.eigen(k)
                if f[-1] > fm or k == n:
                    break
                k = min(2 * k, n)
            keep = f <= fm
            if not np.any(keep):
                raise ValueError(f"f_max = {fm:g} Hz is below the first natural frequency "
                                 f"{f[0]:.4g} Hz of {bridge.name!r}")
            f, phi = f[keep], phi[:, keep]
        else:
            if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
                raise ValueError(f"n_modes must be an integer >= 1; got {n_modes!r}")
            f, phi = bridge.eigen(int(min(n_modes, n)))
        omega = 2 * math.pi * f
        k = f.size
        if modal_damping is None:
            cq = phi.T @ (bridge.C @ phi)
            cq = 0.5 * (cq + cq.T)
            # Rayleigh / proportional damping projects to a diagonal matrix: drop the
            # round-off off-diagonal terms so the reduced system stays diagonal (banded)
            tiny = 1e-9 * max(float(np.max(np.abs(np.diag(cq)))), 1e-300)
            cq[np.abs(cq) < tiny] = 0.0
        else:
            z = np.broadcast_to(np.asarray(modal_damping, dtype=float), (k,))
            if np.any(~np.isfinite(z)) or np.any(z < 0):
                raise ValueError(f"modal_damping must be ratios >= 0; got {modal_damping!r}")
            cq = np.diag(2 * z * omega)
        c = sp.csr_matrix(cq)
        c.eliminate_zeros()
        return cls(M=sp.identity(k, format="csr"), K=sp.diags(omega**2).tocsr(), C=c,
                   x_start=bridge.x_start, x_end=bridge.x_end, y_min=bridge.y_min,
                   y_max=bridge.y_max, name=f"{bridge.name} ({k} modes, <= {f[-1]:.4g} Hz)",
                   dimension=bridge.dimension, parent=bridge, shapes=phi, frequencies=f)

    @property
    def n_modes(self) -> int:
        """Number of retained modes."""
        return self.frequencies.size

    def deck_interpolation(self, x: np.ndarray, y: np.ndarray) -> sp.csr_matrix:
        """Rows ``N(x, y) Phi``, shape (m, n_modes) (dense rows in sparse storage)."""
        return sp.csr_matrix(self.parent.deck_interpolation(x, y) @ self.shapes)

    def moment_interpolation(self, x: np.ndarray) -> sp.csr_matrix:
        """Rows ``Mrow(x) Phi`` of the parent's bending moment, shape (m, n_modes)."""
        return sp.csr_matrix(self.parent.moment_interpolation(x) @ self.shapes)

    @property
    def has_moments(self) -> bool:
        """Whether the parent provides bending moments."""
        return self.parent is not None and self.parent.has_moments

    def eigen(self, k: int = 6) -> tuple[np.ndarray, np.ndarray]:
        """The retained frequencies (Hz) and unit modal vectors (exact, no solve)."""
        if not (isinstance(k, (int, np.integer)) and 1 <= k <= self.n_modes):
            raise ValueError(f"k must be an integer in [1, {self.n_modes}]; got {k!r}")
        return self.frequencies[:k].copy(), np.eye(self.n_modes)[:, :k]

    def expand(self, q: np.ndarray) -> np.ndarray:
        """Full-model DOFs ``Phi q`` from modal coordinates ``q`` (k,) or (k, nt)."""
        return self.shapes @ np.asarray(q)


class ModalBackend(CoupledFEMBackend):
    """The deck reduced to its lowest modes, on the coupled-fem solver (module docstring)."""

    name: ClassVar[str] = "modal"
    description: ClassVar[str] = ("bridge by modal superposition (first modes or a frequency "
                                  "cut-off) + 3D vehicles, contact with lift-off")
    default_options: ClassVar[dict[str, Any]] = {
        **CoupledFEMBackend.default_options, "n_modes": 20, "f_max": None,
        "modal_damping": None}

    def _check_options(self) -> None:
        super()._check_options()
        n = self.options["n_modes"]
        if not (isinstance(n, (int, np.integer)) and n >= 1):
            raise ValueError(f"option n_modes must be an integer >= 1; got {n!r}")
        f = self.options["f_max"]
        if f is not None and not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise ValueError(f"option f_max must be a frequency > 0 (Hz) or None; got {f!r}")

    def modal_bridge(self, bridge: Bridge) -> ModalBridge:
        """The reduced bridge for these options (cached on the bridge object)."""
        o = self.options
        md = o["modal_damping"]
        key = (o["n_modes"] if o["f_max"] is None else None, o["f_max"],
               None if md is None else tuple(np.atleast_1d(md).tolist()))
        cache = bridge.__dict__.setdefault("_modal_cache", {})
        if key not in cache:
            cache[key] = ModalBridge.from_bridge(bridge, n_modes=o["n_modes"], f_max=o["f_max"],
                                                 modal_damping=md)
        return cache[key]

    def _simulate(self, scenario: Scenario) -> SimulationOutput:
        br = scenario.bridge
        if isinstance(br, ModalBridge):
            return super()._simulate(scenario)
        if br.dimension == 2:
            check_mesh(br, self.options["min_elements_per_span"])
        mb = self.modal_bridge(br)
        sc = dataclasses.replace(scenario, bridge=mb)
        out = super()._simulate(sc)
        out["_bridge"] = mb
        out["metadata"].update(n_modes=mb.n_modes, f_modes_max=float(mb.frequencies[-1]))
        return out
