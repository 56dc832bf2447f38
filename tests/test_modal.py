"""The ``modal`` backend's static correction (residual flexibility of the dropped modes).

References computed here, outside the backends: the statics by a direct sparse solve
``K u = f`` of the full FE model for the static wheel loads (``scipy.sparse.linalg.spsolve``);
the dynamics against ``coupled-fem`` (the full model on the same integrator).
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from vbi_backends.backends import simulate
from vbi_backends.bridges import ModalBridge
from vbi_backends.bridges.deck import slab
from vbi_backends.bridges.presets import continuous_slab, girder_bridge
from vbi_backends.motion import VehiclePass
from vbi_backends.scenario import Scenario
from vbi_backends.vehicles import h20_44, moving_force

VEH = h20_44()
PRESETS = {"girder": girder_bridge, "slab": continuous_slab}
_BRIDGES: dict[str, object] = {}


def preset(name: str):
    """One preset object per test session (the modal reduction is cached on it)."""
    if name not in _BRIDGES:
        _BRIDGES[name] = PRESETS[name]()
    return _BRIDGES[name]


def cosine_road(amplitude=0.003, wavelength=5.0, length=200.0):
    """``a (1 - cos)``: zero elevation and slope at x = 0, one profile under every wheel."""
    x = np.arange(0.0, length, 0.02)
    return types.SimpleNamespace(x=x, z=amplitude * (1 - np.cos(2 * math.pi * x / wavelength)))


def direct_static(br, sc, r, steps):
    """Outputs of ``K u = -sum_w N_w^T P0_w`` at the wheel positions of ``steps``, solved
    with spsolve on the full model: (deflections (k, n_out), moments (k, n_mom))."""
    xb = sc.to_bridge_x(r.wheel_x)
    rows_out = br.deck_interpolation(r.output_x, r.output_y)
    rows_mom = br.moment_interpolation(r.moment_x)
    f = np.zeros((br.n_dof, len(steps)))
    for k, n in enumerate(steps):
        on = r.on_deck[n]
        nw = br.deck_interpolation(xb[n, on], r.wheel_y[on])
        f[:, k] = -(nw.T @ r.static_wheel_load[on])
    u = spla.spsolve(sp.csc_matrix(br.K), f).reshape(br.n_dof, -1)
    return (rows_out @ u).T, (rows_mom @ u).T


@pytest.mark.parametrize("name", ["girder", "slab"])
def test_quasi_static_matches_direct_solve(name):
    # the corrected modal statics are those of the full model for any mode count
    # (R + Phi Omega^-2 Phi^T = K^-1): agreement to round-off; the required bound is 0.5 %
    br = preset(name)
    sc = Scenario(bridge=br, vehicle=VEH, speed=25.0)
    r = simulate(sc, backend="modal")
    r0 = simulate(sc, backend="modal", static_correction=False)
    assert r.metadata["n_modes"] == 20 and r.metadata["static_correction"]
    i_max = int(np.argmax(r.static_moment[:, 0]))
    steps = [len(r.t) // 4, len(r.t) // 2, i_max, i_max + 7]
    d_ref, m_ref = direct_static(br, sc, r, steps)
    scale_d = np.max(np.abs(d_ref))
    scale_m = np.max(np.abs(m_ref))
    assert np.max(np.abs(r.static_displacement[steps] - d_ref)) < 5e-3 * scale_d
    assert np.max(np.abs(r.static_moment[steps] - m_ref)) < 5e-3 * scale_m
    # measured: ~1e-9 (round-off); tighter than the required 0.5 %, so a partial correction
    # (e.g. only the deflections) would show
    assert np.max(np.abs(r.static_moment[steps] - m_ref)) < 1e-6 * scale_m
    # the truncated model misses it: 7 % (girder) / 6 % (slab) on the moment
    assert np.max(np.abs(r0.static_moment[steps] - m_ref)) > 0.03 * scale_m


@pytest.mark.parametrize("name", ["girder", "slab"])
def test_slow_crossing_tracks_the_direct_static_solution(name):
    # a very slow crossing (2 m/s) is quasi-static: the corrected DYNAMIC outputs (modal
    # part + residual driven by the current contact forces) follow K^-1 f within 0.5 %
    # (the required bound; the dynamic increment at 2 m/s is ~1e-3, measured below it)
    br = preset(name)
    sc = Scenario(bridge=br, vehicle=VEH, speed=2.0)
    r = simulate(sc, backend="modal")
    i_max = int(np.argmax(r.static_moment[:, 0]))
    steps = [i_max, (i_max + len(r.t)) // 2]
    d_ref, m_ref = direct_static(br, sc, r, steps)
    assert np.max(np.abs(r.displacement[steps] - d_ref)) < 5e-3 * np.max(np.abs(d_ref))
    assert np.max(np.abs(r.moment[steps] - m_ref)) < 5e-3 * np.max(np.abs(m_ref))
    r0 = simulate(sc, backend="modal", static_correction=False)
    assert np.max(np.abs(r0.moment[steps] - m_ref)) > 0.03 * np.max(np.abs(m_ref))


def _daf_gaps(sc, **modal_options):
    rf = simulate(sc, backend="coupled-fem", **{k: v for k, v in modal_options.items()
                                                  if k == "alpha"})
    rm = simulate(sc, backend="modal", **modal_options)
    assert np.allclose(rm.output_x, rf.output_x) and np.allclose(rm.moment_x, rf.moment_x)
    dd = [rm.daf(point=(a, b)) - rf.daf(point=(a, b)) for a, b in zip(rf.output_x, rf.output_y)]
    dm = [rm.daf("moment", a) - rf.daf("moment", a) for a in rf.moment_x]
    dp = np.max(np.abs(rm.contact_force - rf.contact_force)) / np.max(rf.contact_force)
    return np.max(np.abs(dd)), np.max(np.abs(dm)), dp


# required: moment and deflection DAF within 0.005 of coupled-fem at the default
# 20 modes; what is left is the dynamic response of the dropped modes (> 20th frequency)
@pytest.mark.parametrize("name, speed, road", [("girder", 20.0, None), ("slab", 30.0, "cos")])
def test_daf_matches_coupled_fem(name, speed, road):
    sc = Scenario(bridge=preset(name), vehicle=VEH, speed=speed,
                  road=cosine_road() if road else None)
    gap_d, gap_m, gap_p = _daf_gaps(sc)
    assert gap_d < 0.005 and gap_m < 0.005
    assert gap_p < 0.01            # contact forces: 1 % of the peak


@pytest.mark.slow
@pytest.mark.parametrize("name", ["girder", "slab"])
@pytest.mark.parametrize("speed", [10.0, 15.0, 20.0, 25.0, 30.0, 35.0])
@pytest.mark.parametrize("road", [None, "cos"])
def test_daf_matches_coupled_fem_full_range_slow(name, speed, road):
    sc = Scenario(bridge=preset(name), vehicle=VEH, speed=speed,
                  road=cosine_road() if road else None)
    gap_d, gap_m, _ = _daf_gaps(sc)
    assert gap_d < 0.005 and gap_m < 0.005


def test_hht_alpha_and_moving_force_with_vehicle():
    # HHT-alpha weights the contact system by 1 + alpha (the residual term is divided by
    # it); a moving force enters the wheel gaps of a vehicle through R (a known load): the
    # force runs on the left wheel line 0.5 m ahead of the front axle (vehicles may not
    # overlap at the start), where the local (residual) deflection it causes under that
    # wheel is large; against coupled-fem on a small slab (20 modes of ~1,000 DOFs)
    br = slab(16.0, 7.0, 0.5, mesh=(16, 7), damping=0.02)
    passes = [VehiclePass(VEH, 20.0, lane_offset=1.0),
              VehiclePass(moving_force(2e5), 20.0, lane_offset=1.0 + VEH.wheel_y[2],
                          start=VEH.length + 0.5)]
    road = cosine_road(0.004, 3.0, 80.0)
    for opts in ({"alpha": -0.1}, {}):
        sc = Scenario(bridge=br, passes=passes, road=road)
        rf = simulate(sc, backend="coupled-fem", **opts)
        rm = simulate(sc, backend="modal", **opts)
        r0 = simulate(sc, backend="modal", static_correction=False, **opts)
        err = np.max(np.abs(rm.contact_force - rf.contact_force))
        err0 = np.max(np.abs(r0.contact_force - rf.contact_force))
        # measured 1.5e-6 of the peak (5.1e-5 uncorrected; force ahead of the front axle):
        # the dynamic response of the dropped modes and the neglected residual rate in
        # the tyre damping
        assert err < 1e-5 * np.max(rf.contact_force)
        assert err < 0.2 * err0
        assert rm.daf() == pytest.approx(rf.daf(), abs=0.005)


def test_residual_flexibility_identity():
    # A R B^T + (A Phi) Omega^-2 (B Phi)^T = A K^-1 B^T (own dense solve), and R is the
    # flexibility of the dropped modes only: R M Phi = 0 (checked on the touched block)
    br = slab(12.0, 3.0, 0.4, mesh=(12, 4))
    mb = ModalBridge.from_bridge(br, n_modes=6)
    a = br.deck_interpolation(np.array([2.1, 6.0, 9.3]), np.array([0.3, -1.0, 0.0]))
    b = br.moment_interpolation(np.array([6.0]))
    w2 = (2 * np.pi * mb.frequencies) ** 2
    modal = (a @ mb.shapes) @ ((b @ mb.shapes) / w2).T
    exact = a.toarray() @ np.linalg.solve(br.K.toarray(), b.toarray().T)
    assert mb.residual_flexibility(a, b) + modal == pytest.approx(exact, rel=1e-8, abs=1e-14)
    # full-DOF residual block: R M Phi = K^-1 M Phi - Phi Omega^-2 = 0, against the size
    # of either term (Phi Omega^-2): round-off, measured 1e-10 relative
    dofs = np.arange(br.n_dof)
    r = mb.residual_block(dofs)
    rmp = r @ (br.M @ mb.shapes)
    assert np.max(np.abs(rmp)) < 1e-8 * np.max(np.abs(mb.shapes / w2))
    # lazily grown cache: asking again for a subset returns the same numbers
    assert mb.residual_block(dofs[5:40:3]) == pytest.approx(r[np.ix_(dofs[5:40:3],
                                                                      dofs[5:40:3])])


def test_residual_block_bits_do_not_depend_on_request_order():
    # study tasks reach a worker in any order: the block must be bit-identical whatever
    # DOF sets were requested before (studies are bit-reproducible across executors)
    br = slab(12.0, 3.0, 0.4, mesh=(12, 4))
    d1, d2 = np.array([3, 10, 40, 77]), np.array([5, 10, 90, 120])
    a, b, c = (ModalBridge.from_bridge(br, n_modes=6) for _ in range(3))
    a.residual_block(d1)
    c.residual_block(np.union1d(d1, d2))
    ra, rb, rc = a.residual_block(d2), b.residual_block(d2), c.residual_block(d2)
    assert np.array_equal(ra, rb) and np.array_equal(ra, rc)


def test_modal_records_the_coupled_fem_outputs():
    # regression: the reduced bridge had no default_output_points, so on a multi-span
    # deck modal recorded the deck centre (a support region) while coupled-fem recorded
    # every midspan: the "modal - coupled-fem" DAF compared different points
    br = slab(20.0, 4.0, 0.5, spans=[10.0, 10.0], mesh=(20, 4))
    sc = Scenario(bridge=br, vehicle=VEH, speed=20.0)
    rm = simulate(sc, backend="modal")
    rf = simulate(sc, backend="coupled-fem")
    assert rm.output_x == pytest.approx(rf.output_x)
    assert rm.output_x[:2] == pytest.approx([5.0, 15.0])


def test_bad_static_correction_option():
    br = slab(12.0, 3.0, 0.4, mesh=(12, 4))
    sc = Scenario(bridge=br, vehicle=VEH, speed=20.0)
    with pytest.raises(ValueError, match="static_correction must be True or False; got 'yes'"):
        simulate(sc, backend="modal", static_correction="yes")
    with pytest.raises(ValueError, match="static_correction must be True or False"):
        ModalBridge.from_bridge(br, static_correction=1)


def test_static_correction_needs_a_supported_bridge():
    # a stiffness that is not positive definite (here shifted below the first mode) has no
    # static flexibility: ValueError naming the way out, not a LinAlgError from LAPACK
    import dataclasses

    br = slab(12.0, 3.0, 0.4, mesh=(12, 4))
    w1 = 2 * np.pi * br.eigen(1)[0][0]
    bad = dataclasses.replace(br, K=(br.K - 1.5 * w1**2 * br.M).tocsr())
    mb = ModalBridge.from_bridge(bad, n_modes=4)
    with pytest.raises(ValueError, match=r"not positive definite.*static_correction=False"):
        mb.residual_block(np.arange(5))


def test_validation_references_continuous_beam():
    # the validation's own multi-span reference (validation/_reference.py) against closed
    # forms: single span = sin modes and Fryba's series; three equal spans = the known
    # beta L = pi, 3.5564, 4.2975 (tabulated to 4 decimals)
    from validation._reference import (
        BeamData,
        continuous_beam_modes,
        fryba_moving_force,
        moving_force_modal,
    )

    b = BeamData(25.0, 4.865e10, 18358.0)
    one = continuous_beam_modes([25.0], b.EI, b.m, 20)
    assert one.omega == pytest.approx(b.omega(20), rel=1e-12)
    u = moving_force_modal(one, 1e5, 35.0, 25.0 / 35.0, n_quad=20_001)
    t = np.linspace(0.0, 25.0 / 35.0, 801)
    ref = fryba_moving_force(b, 1e5, 35.0, 12.5, t)
    # 20-mode truncation of the deflection series ~ sum_{j >= 21} j^-4 ~ 3e-5 of the peak
    assert np.max(np.abs(u(t, np.array([12.5]))[:, 0] - ref)) < 1e-4 * np.max(np.abs(ref))
    three = continuous_beam_modes([20.0, 20.0, 20.0], b.EI, b.m, 3)
    assert three.beta * 20.0 == pytest.approx([math.pi, 3.5564, 4.2975], abs=1e-4)


def test_modal_run_after_re_damping_uses_the_new_damping():
    # the reduced bridge is cached on the bridge object; re-damping it in place must not
    # reuse the old damping. Reference: a freshly built bridge with the new damping (the
    # same inputs on the same code path: equal to round-off), and the projected modal
    # damping Phi^T C Phi of the new C computed here
    from vbi_backends.backends.modal import ModalBackend
    from vbi_backends.bridges import beam

    def fresh(zeta):
        return beam(spans=[25.0], EI=4.865e10, mass_per_length=18358.0,
                    n_elements=40).with_rayleigh_damping(zeta)

    br = fresh(0.0)
    veh = h20_44().planar()
    undamped = simulate(Scenario(bridge=br, vehicle=veh, speed=25.0), backend="modal")
    br.with_rayleigh_damping(0.10)
    redamped = simulate(Scenario(bridge=br, vehicle=veh, speed=25.0), backend="modal")
    ref = simulate(Scenario(bridge=fresh(0.10), vehicle=veh, speed=25.0), backend="modal")
    scale = np.max(np.abs(ref.displacement))
    np.testing.assert_allclose(redamped.displacement, ref.displacement, rtol=0,
                               atol=1e-9 * scale)
    # 10 % damping changes the response far above round-off
    assert np.max(np.abs(undamped.displacement - ref.displacement)) > 1e-3 * scale
    mb = ModalBackend().modal_bridge(br)
    cq = mb.shapes.T @ (br.C @ mb.shapes)
    np.testing.assert_allclose(np.diag(mb.C.toarray()), np.diag(cq), rtol=1e-12)


def test_penalty_has_one_name_on_every_backend():
    # `penalty` (coupled-fem / modal) and `contact_stiffness` (planar / vertical) are one
    # option: each backend accepts both names, stores its own, and refuses two values
    import warnings

    from vbi_backends.backends import get_backend

    for name, own in (("coupled-fem", "penalty"), ("modal", "penalty"),
                      ("planar", "contact_stiffness"), ("vertical", "contact_stiffness")):
        cls = get_backend(name)
        with warnings.catch_warnings():
            warnings.simplefilter("error")           # no UnknownOptionWarning for either
            for key in ("penalty", "contact_stiffness"):
                assert cls(**{key: 3.0e8}).options[own] == 3.0e8
        assert cls(penalty=3.0e8, contact_stiffness=3.0e8).options[own] == 3.0e8
        with pytest.raises(ValueError, match="alias"):
            cls(penalty=3.0e8, contact_stiffness=4.0e8)
    # the same physics through either name: a planar run with penalty= equals one with
    # contact_stiffness= (same inputs, same code path)
    from vbi_backends.bridges import beam

    sc = Scenario(bridge=beam(spans=[20.0], n_elements=20), vehicle=h20_44(), speed=20.0)
    a = simulate(sc, backend="planar", penalty=5e8)
    b = simulate(sc, backend="planar", contact_stiffness=5e8)
    c = simulate(sc, backend="planar")
    np.testing.assert_allclose(a.contact_force, b.contact_force, rtol=0, atol=1e-9)
    assert np.max(np.abs(a.contact_force - c.contact_force)) > 0
