"""OpenCRG and NPZ surface files: round trips checked with pyopencrg directly,
metadata, and bad input (no partial file)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import roadsurf as rs
from roadsurf.io import read_crg, read_surface, write_crg, write_surface
from roadsurf.surface import Surface

pyopencrg = pytest.importorskip("pyopencrg")


@pytest.fixture(scope="module")
def surf():
    return rs.surface(rs.ISO8608("C"), 12.0, 3.0, 0.1, seed=11)


# Storage precision of each OpenCRG data format (absolute, relative to max |z|):
# KRBI float32 (round to nearest: 2^-24 relative), KDBI float64 (exact), LRFI
# 10 characters (pyopencrg writes ~7 significant digits: measured 5e-8 m on
# heights of ~4e-2 m, allow 1e-5 relative), LDFI 20 characters (~1e-16).
PRECISION = {"KRBI": 2.0**-24, "KDBI": 0.0, "LRFI": 1e-5, "LDFI": 1e-15}


@pytest.mark.parametrize("fmt", sorted(PRECISION))
def test_crg_round_trip_read_back_with_pyopencrg(tmp_path, surf, fmt):
    path = write_crg(surf, tmp_path / "road.crg", fmt=fmt)
    road = pyopencrg.read(str(path))                       # independent reader
    assert road.shape == (surf.nx, surf.ny)                # OpenCRG grid is (nu, nv)
    assert road.u_inc == pytest.approx(surf.dx, rel=1e-12)
    np.testing.assert_allclose(road.u, surf.x, atol=1e-9)
    np.testing.assert_allclose(road.v, surf.y, atol=1e-9)
    zmax = np.abs(surf.z).max()
    np.testing.assert_allclose(road.z.T, surf.z, rtol=0, atol=PRECISION[fmt] * zmax + 1e-300)
    assert road.is_straight and not road.check().errors
    # pyopencrg evaluates the road between grid points: bilinear, so at a node it
    # returns the node value
    assert road.uv_to_z(surf.x[7], surf.y[5]) == pytest.approx(surf.z[5, 7],
                                                               abs=PRECISION[fmt] * zmax + 1e-12)


def test_read_crg_restores_surface_and_metadata(tmp_path, surf):
    path = write_crg(surf, tmp_path / "road.crg", fmt="KDBI")
    back = read_crg(path)
    assert isinstance(back, Surface)
    assert np.array_equal(back.z, surf.z)
    np.testing.assert_allclose(back.x, surf.x, atol=1e-12)
    np.testing.assert_allclose(back.y, surf.y, atol=1e-12)
    assert back.psd == surf.psd and back.method == "fft" and back.seed == surf.seed
    assert back.meta["crg_reference"]["straight"] is True
    # a file written by pyopencrg alone (no roadsurf metadata) also reads
    z = np.zeros((11, 4))
    z[5] = 0.01
    pyopencrg.CrgRoad(z, u_inc=0.5, v=[-0.6, -0.2, 0.2, 0.6]).save(str(tmp_path / "bump.crg"))
    b = read_crg(tmp_path / "bump.crg")
    assert b.psd is None and b.z.shape == (4, 11) and b.z[2, 5] == pytest.approx(0.01)
    assert b.track(0.0).z.max() == pytest.approx(0.01)


def test_surface_npz_round_trip(tmp_path, surf):
    p = write_surface(tmp_path / "s.npz", surf)
    back = read_surface(p)
    assert np.array_equal(back.z, surf.z) and np.array_equal(back.y, surf.y)
    assert back.psd == surf.psd and back.meta["pad"] == 2.0
    back2 = Surface.load(surf.save(tmp_path / "t.crg"))
    np.testing.assert_allclose(back2.z, surf.z, atol=2.0**-24 * np.abs(surf.z).max())


def test_bad_paths_and_formats_leave_no_file(tmp_path, surf, monkeypatch):
    with pytest.raises(ValueError, match="does not exist"):
        write_crg(surf, tmp_path / "missing" / "road.crg")
    with pytest.raises(ValueError, match="fmt"):
        write_crg(surf, tmp_path / "road.crg", fmt="XYZ")
    with pytest.raises(ValueError, match="format"):
        write_surface(tmp_path / "road.txt", surf)
    with pytest.raises(ValueError, match="surface"):
        write_crg(np.zeros((3, 3)), tmp_path / "road.crg")
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    try:
        if not os.access(ro, os.W_OK):  # root ignores permissions
            with pytest.raises(ValueError, match="not writable"):
                write_crg(surf, ro / "road.crg")
    finally:
        os.chmod(ro, 0o700)
    uneven = Surface(x=np.array([0.0, 0.1, 0.3]), y=np.array([-1.0, 1.0]), z=np.zeros((2, 3)))
    with pytest.raises(ValueError, match="uniformly spaced"):
        write_crg(uneven, tmp_path / "road.crg")
    # a failure inside the writer (disk full, ...) removes the temporary file
    def broken_save(self, path, fmt="KRBI"):
        with open(path, "wb") as fh:
            fh.write(b"partial")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pyopencrg.CrgRoad, "save", broken_save)
    with pytest.raises(OSError):
        write_crg(surf, tmp_path / "full.crg")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro"]


@pytest.mark.filterwarnings("ignore::pyopencrg.CrgCheckWarning")  # NaN hole, refused below
def test_read_bad_files(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        read_crg(tmp_path / "none.crg")
    junk = tmp_path / "junk.crg"
    junk.write_text("this is not an OpenCRG file\n")
    with pytest.raises(ValueError, match="OpenCRG"):
        read_crg(junk)
    z = np.zeros((5, 3))
    z[2, 1] = np.nan
    pyopencrg.CrgRoad(z, u_inc=0.1, v=[-0.1, 0.0, 0.1]).save(str(tmp_path / "hole.crg"))
    with pytest.raises(ValueError, match="NaN"):
        read_crg(tmp_path / "hole.crg")
    np.savez(tmp_path / "s.npz", x_m=np.arange(3.0))
    with pytest.raises(ValueError, match="missing arrays"):
        read_surface(tmp_path / "s.npz")
