"""Accelerometer model of an instrumented vehicle, seeded and paired like the roads.

:class:`Accelerometer` turns a simulated acceleration history (the integrator's fine
time grid) into what a data logger records, in this order:

1. anti-alias filter: a causal Butterworth low-pass (``antialias_order``, corner
   ``antialias * sampling_rate``; the analog filter in front of the converter) on the
   fine grid;
2. sampling at ``sampling_rate`` Hz (linear interpolation of the filtered history);
3. noise: white, Gaussian, one-sided density ``noise_density`` ((m/s^2)/sqrt(Hz)),
   i.e. standard deviation ``noise_density * sqrt(sampling_rate / 2)`` per sample;
4. quantisation: rounding to ``resolution`` (m/s^2 per LSB) and clipping at
   ``+-full_scale``;
5. position error: the logger's position tag (GPS / odometer) of the record is off
   by a constant ``dx ~ N(0, position_error)`` m per crossing (returned, to be added to
   the assumed vehicle positions).

Random numbers: :func:`sensor_seed` derives the generator of channel ``c`` from the
task's :class:`numpy.random.SeedSequence` (``SeedSequence(study_seed, sample)``) by a
FIXED spawn key ``(..., SENSOR_STREAM, c)``: the draw depends only on the study seed,
the sample and the channel, so it is the same for every road description, speed and
damage state of a sample (paired like the road), and independent of the road's own
stream.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.signal as sig

from roadsurf.checks import check_positive

from .signals import butterworth_sos

__all__ = ["SENSOR_STREAM", "Accelerometer", "sensor_seed"]

#: Spawn-key element of the sensor streams (any fixed number apart from the road's).
SENSOR_STREAM = 0x5E45


def sensor_seed(seed: Any, channel: int = 0) -> np.random.SeedSequence:
    """The seed sequence of sensor channel ``channel`` of a task (module docstring).

    Parameters
    ----------
    seed : SeedSequence or int
        The task's seed sequence (an int is read as ``SeedSequence(seed)``).
    channel : int
        Channel number, >= 0.
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    if not (isinstance(channel, (int, np.integer)) and channel >= 0):
        raise ValueError(f"channel must be an integer >= 0; got {channel!r}")
    return np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, SENSOR_STREAM,
                                                         int(channel)))


@dataclass(frozen=True)
class Accelerometer:
    """A vehicle-mounted accelerometer channel and its logger (module docstring).

    Parameters
    ----------
    noise_density : float
        One-sided noise density, (m/s^2)/sqrt(Hz), >= 0 (MEMS: 1e-3 to 1e-2; piezo
        ICP: ~1e-4).
    sampling_rate : float
        Hz, > 0.
    antialias : float or None
        Low-pass corner as a fraction of ``sampling_rate`` (in (0, 0.5)); None: none.
    antialias_order : int
        Butterworth order of the anti-alias filter.
    resolution : float
        Quantisation step, m/s^2 (0: none).
    full_scale : float
        Clipping level, m/s^2 (inf: none).
    position_error : float
        Standard deviation of the constant position-tag error, m.
    """

    noise_density: float = 0.0
    sampling_rate: float = 200.0
    antialias: float | None = 0.4
    antialias_order: int = 8
    resolution: float = 0.0
    full_scale: float = math.inf
    position_error: float = 0.0

    def __post_init__(self) -> None:
        check_positive("noise_density", self.noise_density, allow_zero=True)
        check_positive("sampling_rate", self.sampling_rate)
        check_positive("resolution", self.resolution, allow_zero=True)
        check_positive("full_scale", self.full_scale, allow_inf=True)
        check_positive("position_error", self.position_error, allow_zero=True)
        if self.antialias is not None and not 0 < float(self.antialias) < 0.5:
            raise ValueError(f"antialias must be a fraction of the sampling rate in (0, 0.5) "
                             f"or None; got {self.antialias!r}")
        if not (isinstance(self.antialias_order, (int, np.integer)) and self.antialias_order >= 1):
            raise ValueError(f"antialias_order must be an integer >= 1; got "
                             f"{self.antialias_order!r}")

    @classmethod
    def from_table(cls, table: dict[str, Any] | None) -> Accelerometer:
        """From a ``[driveby.sensor]`` TOML table (keys = the parameters)."""
        table = dict(table or {})
        names = set(cls.__dataclass_fields__)
        extra = sorted(set(table) - names)
        if extra:
            raise ValueError(f"[driveby.sensor]: unknown key(s) {extra}; allowed: {sorted(names)}")
        return cls(**table)

    def measure(self, t: np.ndarray, a: np.ndarray, seed: Any = None
                ) -> tuple[np.ndarray, np.ndarray, float]:
        """Record accelerations ``a`` (nt,) or (nt, n_channels) given at times ``t`` (s).

        Parameters
        ----------
        t : ndarray, shape (nt,)
            Uniform time grid of the simulation, s.
        a : ndarray, shape (nt,) or (nt, n_channels)
            Accelerations, m/s^2.
        seed : SeedSequence, int, Generator or None
            Noise and position draws (use :func:`sensor_seed`).

        Returns
        -------
        ts : ndarray, shape (ns,)
            Sample times, s.
        samples : ndarray, shape (ns,) or (ns, n_channels)
            Recorded accelerations, m/s^2.
        dx : float
            Position-tag error of the record, m.
        """
        t = np.asarray(t, dtype=float)
        a = np.asarray(a, dtype=float)
        dt = float(t[1] - t[0])
        fs = float(self.sampling_rate)
        if fs > 1.0 / dt * (1 + 1e-9):
            raise ValueError(f"sampling_rate {fs:g} Hz is above the simulation's rate "
                             f"{1 / dt:g} Hz; use a smaller dt")
        x = a
        if self.antialias is not None:
            sos = butterworth_sos(self.antialias_order, float(self.antialias) * fs, "lowpass",
                                  1.0 / dt)
            x = sig.sosfilt(sos, a, axis=0)
        ts = np.arange(t[0], t[-1] + 1e-12, 1.0 / fs)
        x2 = x.reshape(len(t), -1)
        s = np.stack([np.interp(ts, t, x2[:, j]) for j in range(x2.shape[1])], axis=1)
        rng = np.random.default_rng(seed)
        if self.noise_density > 0:
            s = s + rng.standard_normal(s.shape) * self.noise_density * math.sqrt(fs / 2)
        if self.resolution > 0:
            s = np.round(s / self.resolution) * self.resolution
        s = np.clip(s, -self.full_scale, self.full_scale)
        dx = float(rng.standard_normal() * self.position_error) if self.position_error else 0.0
        return ts, s.reshape((ts.size, *a.shape[1:])), dx
