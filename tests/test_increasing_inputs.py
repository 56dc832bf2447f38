"""Non-increasing road and speed-profile abscissae are refused by the one shared check
(:func:`roadsurf.checks.check_increasing`), naming the parameter and the first bad entry."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from vbi_backends.contact import road_kind
from vbi_backends.motion import SpeedProfile


def test_road_x_not_increasing_names_the_first_bad_sample():
    road = SimpleNamespace(x=np.array([0.0, 1.0, 1.0, 2.0]), z=np.zeros(4))
    with pytest.raises(ValueError, match=r"road.x must be strictly increasing \(m\); "
                                         r"road.x\[2\] = 1.0 follows 1.0"):
        road_kind(road)


def test_road_x_nan_is_refused():
    road = SimpleNamespace(x=np.array([0.0, np.nan, 2.0]), z=np.zeros(3))
    with pytest.raises(ValueError, match=r"road\.x must be a 1D increasing array"):
        road_kind(road)


def test_track_offsets_not_increasing_are_refused():
    road = SimpleNamespace(x=np.arange(3.0), y=np.array([0.5, -0.5]), z=np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"road.y must be strictly increasing \(m, track "
                                         r"offsets\); road.y\[1\] = -0.5 follows 0.5"):
        road_kind(road)
    road.y = np.array([0.0, np.nan])
    with pytest.raises(ValueError, match=r"road\.y \(track offsets\) must be finite"):
        road_kind(road)


def test_increasing_inputs_are_accepted():
    assert road_kind(SimpleNamespace(x=np.arange(3.0), z=np.zeros(3))) == "profile"
    road = SimpleNamespace(x=np.arange(3.0), y=np.array([-0.5, 0.5]), z=np.zeros((2, 3)))
    assert road_kind(road) == "tracks"
    assert SpeedProfile((0.0, 1.0, 2.0), (10.0, 5.0, 0.0)).stop_time == 2.0


def test_speed_profile_times_not_increasing():
    with pytest.raises(ValueError, match=r"SpeedProfile t must be strictly increasing \(s\); "
                                         r"SpeedProfile t\[2\] = 0.5 follows 1.0; got"):
        SpeedProfile((0.0, 1.0, 0.5), (10.0, 5.0, 0.0))
    with pytest.raises(ValueError, match="must start at 0 s"):
        SpeedProfile((1.0, 2.0), (10.0, 5.0))
