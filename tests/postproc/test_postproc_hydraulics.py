"""Spillway hydraulics: dc/Vc, Y90/V90, discharge, energies, eta, steady windows."""

import copy
import json
import math

import numpy as np
import pytest
from pp_synthetic import lattice, make_snapshot

from postproc.errors import MeasureError
from postproc.hydraulics import (
    critical_depth,
    critical_velocity,
    crossing_flux,
    dissipation_rate,
    energy_downstream,
    energy_upstream,
    line_points,
    mean_profile_y90,
    profile,
    section_discharge,
    section_particles,
    steady_window,
    time_average,
    y90_v90,
)
from postproc.measure import air_concentration
from postproc.spillway import SpillwaySpec, analyse_series, analyse_snapshot


@pytest.mark.parametrize(
    "q,dc,vc",
    # validation-data.md section 3.1 (UQ run Q22 and the parametric grid)
    [(0.058, 0.0700, 0.829), (0.1188, 0.1129, 1.0524), (0.1905, 0.1547, 1.2317),
     (0.2448, 0.1828, 1.3391)],
)
def test_critical_depth_and_velocity(q, dc, vc):
    assert critical_depth(q) == pytest.approx(dc, abs=6e-5)
    assert critical_velocity(q) == pytest.approx(vc, abs=6e-4)


def test_y90_v90_linear_and_tanh_profiles():
    """Known crossings: C = y/0.1 reaches 0.9 at y = 0.09; a tanh profile at y50 + w atanh(0.8)."""
    y = np.arange(0.0, 0.2, 0.0037)
    v = 2.0 * (y / 0.09) ** (1 / 6)
    y90, v90 = y90_v90(y, np.minimum(y / 0.1, 1.0), v)
    assert y90 == pytest.approx(0.09, abs=1e-12)
    assert v90 == pytest.approx(2.0, rel=2e-3)
    y50, w = 0.07, 0.01
    y = np.arange(0.0, 0.2, 0.0005)
    c = 0.5 * (1.0 + np.tanh((y - y50) / w))
    y90, _ = y90_v90(y, c)
    assert y90 == pytest.approx(y50 + w * math.atanh(0.8), abs=2e-5)
    assert math.isnan(y90_v90(y, 0.5 * c)[0])


@pytest.mark.parametrize("n_exp,cmean", [(6.0, 0.2), (4.0, 0.35)])
def test_continuity_consistency_of_y90_v90(n_exp, cmean):
    """validation-data.md 3.4: with V = V90 (y/Y90)^(1/N) and uniform C = Cmean below Y90,
    (Y90/dc)(V90/Vc) = (N + 1)/(N (1 - Cmean)) when q is the discharge of that profile."""
    y90, v90 = 0.05, 2.5
    y = np.linspace(0.0, y90, 20001)
    q, _ = section_discharge(y, np.full_like(y, cmean), v90 * (y / y90) ** (1.0 / n_exp))
    lhs = (y90 / critical_depth(q)) * (v90 / critical_velocity(q))
    assert lhs == pytest.approx((n_exp + 1) / (n_exp * (1 - cmean)), rel=1e-3)


def test_eta_worked_example():
    """method.md section 3, worked by hand: crest 1.00 m above section 2-2, surface 0.20 m above
    the crest with v1 = 0.5 m/s; h2 = 0.05 m on alpha = 30 deg with v2 = 3.0 m/s; g = 9.81.
    E1 = 1.00 + 0.20 + 0.25/19.62 = 1.2127421 m; E2 = 0.05 cos 30 + 9/19.62
    = 0.0433013 + 0.4587156 = 0.5020169 m; eta = (1.2127421 - 0.5020169)/1.2127421 = 58.605 %."""
    e1 = energy_upstream(z_crest=1.0, z_datum=0.0, z_surface=1.2, v1=0.5)
    e2 = energy_downstream(h2=0.05, v2=3.0, alpha=math.radians(30.0))
    assert e1 == pytest.approx(1.2127421, abs=1e-7)
    assert e2 == pytest.approx(0.5020169, abs=1e-7)
    assert dissipation_rate(e1, e2) == pytest.approx(58.605, abs=1e-3)


def _inclined_uniform_flow(alpha_deg, depth, speed, dp=0.005, length=0.6):
    """2-D layer of water of thickness ``depth`` on a plane bed inclined at alpha, moving
    uniformly at ``speed`` down the slope, on three layers of wall particles."""
    a = math.radians(alpha_deg)
    t = np.array([math.cos(a), -math.sin(a)])
    n = np.array([math.sin(a), math.cos(a)])
    local_f = lattice(dp, (0.0, 0.0, 0.0), (length, 0.0, depth))
    local_b = lattice(dp, (0.0, 0.0, -3 * dp), (length, 0.0, 0.0))

    def to_world(p):
        xz = p[:, [0]] * t[None, :] + p[:, [2]] * n[None, :]
        return np.c_[xz[:, 0], np.zeros(len(p)), xz[:, 1]]

    vel = (speed * t[0], 0.0, speed * t[1])
    return make_snapshot(to_world(local_f), dp, 2, vel=vel, bound_pos=to_world(local_b)), t, n


def test_discharge_of_uniform_flow_within_one_percent():
    """A horizontal uniform flow (depth 0.1 m, 1.5 m/s): q = U d within 1 % on a vertical."""
    snap, _, _ = _inclined_uniform_flow(0.0, 0.1, 1.5)
    z = np.arange(0.0, 0.2, 0.001)
    pts = line_points((0.3, 0.0), (0.0, 1.0), z)
    c, u = profile(snap, pts, (1.0, 0.0))
    q, d = section_discharge(z, c, u)
    assert q == pytest.approx(0.15, rel=0.01)
    assert d == pytest.approx(0.1, rel=0.01)


def test_spillway_sections_on_inclined_uniform_flow(tmp_path):
    """Section 2-2 normal to a 21.8 deg bed: q2, h2, v2 and E2 of a known uniform layer."""
    alpha, depth, speed = 21.8, 0.06, 2.0
    snap, t, n = _inclined_uniform_flow(alpha, depth, speed)
    edges = [list(s * t) for s in (0.2, 0.3, 0.4)]
    spec_file = tmp_path / "spill.json"
    spec_file.write_text(json.dumps({
        "edges": [[float(a), float(b)] for a, b in edges], "ymax": 0.15, "dy": 0.001, "q": 0.12,
        "section2": {"x": float(0.35 * t[0]), "zbed": float(0.35 * t[1]), "length": 0.15},
    }))
    spec = SpillwaySpec.load(spec_file)
    res = analyse_snapshot(snap, spec)
    s = res.scalars
    assert s["q2"] == pytest.approx(depth * speed, rel=0.01)
    assert s["h2"] == pytest.approx(depth, rel=0.01)
    assert s["v2"] == pytest.approx(speed, rel=0.01)
    a = math.radians(alpha)
    assert s["E2"] == pytest.approx(depth * math.cos(a) + speed**2 / (2 * 9.81), rel=0.01)
    # Y90 of a sharp single-phase layer lies just above its surface (within the kernel support)
    for k in range(3):
        assert depth < s[f"Y90_{k}"] < depth + 2 * snap.meta["h"]
        assert s[f"V90_{k}"] == pytest.approx(speed, rel=1e-3)
    later = analyse_snapshot(snap, spec, part=1)
    later.time = 1.0
    out = analyse_series([res, later], SpillwaySpec(**{**spec.__dict__, "steady": (0.0, 1.0)}))
    row = out.summary.set_index("quantity").loc["Y90_0"]
    assert row["normalised"] == pytest.approx(s["Y90_0"] / critical_depth(0.12))
    assert row["std"] == pytest.approx(0.0, abs=1e-12)
    # the same layer 0.01 s later, moved by 4 dp down the slope (ids kept): 4 columns of
    # particles crossed section 2-2, q2p = 4 dp d / 0.01 s = U d exactly
    moved = copy.deepcopy(snap)
    fluid = moved.ptype == 1
    moved.pos[fluid, 0] += speed * 0.01 * t[0]
    moved.pos[fluid, 2] += speed * 0.01 * t[1]
    moved.time = 0.01
    flow = analyse_series([res, analyse_snapshot(moved, spec, part=1)],
                          SpillwaySpec(**{**spec.__dict__, "steady": (0.0, 0.01)}))
    assert math.isnan(flow.table["q2p"].iloc[0])
    assert flow.table["q2p"].iloc[1] == pytest.approx(depth * speed, rel=1e-9)
    # a steady layer: the time-mean profile's Y90 is the snapshots' Y90
    prow = out.summary.set_index("quantity").loc["Y90p_0"]
    assert prow["mean"] == pytest.approx(s["Y90_0"], rel=1e-12)
    assert out.summary.set_index("quantity").loc["V90p_0", "mean"] == pytest.approx(
        s["V90_0"], rel=1e-12)


def _layer_profile(y, bottom, top, speed):
    """A sharp water layer between ``bottom`` and ``top`` (C 0 inside, 1 outside)."""
    c = np.where((y >= bottom) & (y < top), 0.0, 1.0)
    return c, np.where(c < 1.0, speed, np.nan)


def test_mean_profile_y90_is_the_probes_y90_not_the_snapshots_mean():
    """Y90 as a phase-detection probe measures it: where the time-mean C reaches 0.9.

    Chanson & Toombes (2002) time-average the void fraction at each y. Half the snapshots carry
    a layer on the bed up to 0.04 m; the other half a jet between 0.02 and 0.06 m with air
    under it, whose snapshot Y90 is at the bed (C = 1 there). The time-mean C is 0.5 over
    0-0.02 m, 0 over 0.02-0.04 m, 0.5 over 0.04-0.06 m and 1 above, so its Y90 is at 0.06 m,
    the top of the jet, while the snapshots' Y90 average to 0.02 m.
    """
    y = np.round(np.arange(0.0, 0.1, 0.001), 6)
    t = np.arange(16) * 0.1
    c = np.empty((16, len(y)))
    v = np.empty((16, len(y)))
    for i in range(16):
        c[i], v[i] = (_layer_profile(y, 0.0, 0.04, 2.0) if i % 2 == 0
                      else _layer_profile(y, 0.02, 0.06, 3.0))
    snap_y90 = [y90_v90(y, c[i])[0] for i in range(16)]
    assert np.mean(snap_y90) == pytest.approx(0.02, abs=1e-3)
    y90, v90, y90_se, v90_se, b = mean_profile_y90(t, y, c, v, (0.0, 1.5))
    assert 0.059 <= y90 <= 0.061
    assert v90 == pytest.approx(3.0)  # only the jet is there
    # every batch holds both states alike: no spread between batch means
    assert b == 8
    assert y90_se == pytest.approx(0.0, abs=1e-12)
    assert v90_se == pytest.approx(0.0, abs=1e-12)


def test_mean_profile_y90_standard_error_by_batches():
    """Batches of a drifting layer depth: SE = std of the batch Y90s / sqrt(b)."""
    y = np.round(np.arange(0.0, 0.1, 0.0005), 6)
    t = np.arange(16) * 0.1
    depths = 0.03 + 0.001 * np.arange(16)
    c = np.stack([_layer_profile(y, 0.0, d, 1.0)[0] for d in depths])
    v = np.stack([_layer_profile(y, 0.0, d, 1.0)[1] for d in depths])
    y90, _, se, _, b = mean_profile_y90(t, y, c, v, (0.0, 1.5), batches=4)
    # 4 batches of 4 layers: a batch's mean C is the share of its layers whose top lies
    # below y, so it crosses 0.9 between 0.75 and 1, at the top of the batch's deepest layer
    per = np.array([y90_v90(y, c[4 * j:4 * j + 4].mean(axis=0))[0] for j in range(4)])
    assert b == 4
    assert se == pytest.approx(np.std(per, ddof=1) / 2.0, rel=1e-12)
    assert se > 0
    assert y90 == pytest.approx(y90_v90(y, c.mean(axis=0))[0])
    # outside any snapshot: nothing measured
    assert math.isnan(mean_profile_y90(t, y, c, v, (5.0, 6.0))[0])


def test_two_phase_air_concentration():
    """Air share of the kernel-weighted volume: 0 in water, 1 in air, about 0.5 at the interface."""
    dp = 0.01
    pos = lattice(dp, (0.0, 0.0, 0.0), (0.4, 0.0, 0.4))
    phase = (pos[:, 2] > 0.2).astype(np.uint8)
    snap = make_snapshot(pos, dp, 2, phase=phase)
    c = air_concentration(snap, np.array([[0.2, 0, 0.1], [0.2, 0, 0.3], [0.2, 0, 0.2]]))
    assert c[0] == pytest.approx(0.0, abs=1e-12)
    assert c[1] == pytest.approx(1.0, abs=1e-12)
    assert c[2] == pytest.approx(0.5, abs=0.02)


def test_steady_window_and_averages():
    """An exponential approach settles after a few time constants; noise alone is steady."""
    t = np.linspace(0.0, 20.0, 201)
    x = 1.0 - np.exp(-t / 1.0)
    t0, t1 = steady_window(t, x, rtol=0.01)
    assert 2.0 <= t0 <= 8.0 and t1 == 20.0
    mean, std, n = time_average(t, x, (t0, t1))
    assert mean == pytest.approx(1.0, rel=0.01) and n == int(np.sum(t >= t0 - 1e-9))
    noise = 5.0 + 0.3 * np.random.default_rng(3).standard_normal(len(t))
    assert steady_window(t, noise)[0] <= 2.0
    mean, std, _ = time_average(t, noise, (0.0, 20.0))
    assert std == pytest.approx(0.3, rel=0.2)
    with pytest.raises(MeasureError, match="does not settle"):
        steady_window(t, 1.0 + t)


def test_two_phase_profile_uses_water_velocity_only():
    """Water layer (0.05 m, 2 m/s) under still air on a 30 deg bed: C from phase volumes rises
    through 0.5 at the interface; V at Y90 is the water's velocity, not the air's."""
    alpha, depth, dp = 30.0, 0.05, 0.005
    a = math.radians(alpha)
    t = np.array([math.cos(a), -math.sin(a)])
    n = np.array([math.sin(a), math.cos(a)])
    local = lattice(dp, (0.0, 0.0, 0.0), (0.4, 0.0, 0.12))
    wall = lattice(dp, (0.0, 0.0, -3 * dp), (0.4, 0.0, 0.0))

    def world(p):
        xz = p[:, [0]] * t[None, :] + p[:, [2]] * n[None, :]
        return np.c_[xz[:, 0], np.zeros(len(p)), xz[:, 1]]

    phase = (local[:, 2] > depth).astype(np.uint8)
    vel = np.where(phase[:, None] == 0, 2.0 * np.array([t[0], 0.0, t[1]])[None, :], 0.0)
    snap = make_snapshot(world(local), dp, 2, vel=vel, bound_pos=world(wall), phase=phase)
    y = np.arange(0.0, 0.11, 0.0005)
    c, v = profile(snap, line_points(0.2 * t, n, y), t)
    assert c[y < depth - 2 * snap.meta["h"]] == pytest.approx(0.0, abs=1e-12)
    assert np.interp(depth, y, c) == pytest.approx(0.5, abs=0.03)
    y90, v90 = y90_v90(y, c, v)
    assert depth < y90 < depth + 2 * snap.meta["h"]
    assert v90 == pytest.approx(2.0, rel=1e-6)


def test_water_volume_between_sections_and_storage_rate(tmp_path):
    """V12 counts the water between sections 1-1 and 2-2 (particle volumes m/rho, buffer and
    air left out), and dV12/dt over the window is the storage rate q1 - q2 of the mass balance:
    a layer that lengthens by L per second at depth d stores d L per second."""
    from postproc.hydraulics import water_volume_between

    dp, depth = 0.01, 0.05
    spec_file = tmp_path / "spill.json"
    spec_file.write_text(json.dumps({
        "edges": [[0.6, 0.0], [0.7, 0.0]], "ymax": 0.1, "dy": 0.002, "q": 0.05,
        "section1": {"x": 0.1, "zbed": 0.0, "ztop": 0.2},
        "section2": {"x": 0.9, "zbed": 0.0, "length": 0.1}, "steady": [0.0, 2.0]}))
    spec = SpillwaySpec.load(spec_file)
    results = []
    for k, length in enumerate((0.5, 0.6, 0.7)):  # the layer front at x = length
        pos = lattice(dp, (0.0, 0.0, 0.0), (length, 0.0, depth))
        snap = make_snapshot(pos, dp, 2, time=float(k))
        expected = depth * (min(length, 0.9) - 0.1)
        assert water_volume_between(snap, 0.1, 0.9) == pytest.approx(expected, rel=1e-9)
        results.append(analyse_snapshot(snap, spec, part=k))
    snap.ptype[:] = 3  # buffer particles are not water of the domain
    assert water_volume_between(snap, 0.1, 0.9) == 0.0
    out = analyse_series(results, spec)
    row = out.summary.set_index("quantity").loc["dV12/dt"]
    assert row["mean"] == pytest.approx(depth * 0.1, rel=1e-9)
    assert row["normalised"] == pytest.approx(depth * 0.1 / 0.05, rel=1e-9)


def _moving_layer(dp, depth, shift, time, extra=None):
    """A water layer 0 < x < 1 m, 0 < z < depth, moved by ``shift`` in x (ids kept)."""
    pos = lattice(dp, (0.0, 0.0, 0.0), (1.0, 0.0, depth))
    pos[:, 0] += shift
    if extra is not None:
        pos = np.concatenate([pos, extra])
    return make_snapshot(pos, dp, 2, time=time)


def test_crossing_flux_counts_a_uniform_layer():
    """A layer of depth d moving at U through a vertical section carries q = U d.

    Between snapshots 0.1 s apart the layer moves 5 dp, so 5 columns of particles (m/rho =
    dp^2 each) cross the section at x = 0.5 m: 5 dp d / 0.1 s = U d exactly.
    """
    dp, depth, speed, dt = 0.01, 0.1, 0.5, 0.1
    kw = dict(origin=(0.5, 0.0), along=np.array([0.0, 1.0]), downstream=np.array([1.0, 0.0]),
              band=0.3)
    a = section_particles(_moving_layer(dp, depth, 0.0, 0.0), **kw)
    b = section_particles(_moving_layer(dp, depth, speed * dt, dt), **kw)
    assert crossing_flux(a, b, length=0.2) == pytest.approx(speed * depth, rel=1e-12)
    assert math.isnan(crossing_flux(b, a, length=0.2))  # snapshots out of time order
    # the same motion backwards: the flux changes sign
    back = section_particles(_moving_layer(dp, depth, 0.0, 2 * dt), **kw)
    assert crossing_flux(b, back, length=0.2) == pytest.approx(-speed * depth, rel=1e-12)
    # a section shorter than the layer's depth counts only its own part of the flux
    assert crossing_flux(a, b, length=0.05) == pytest.approx(speed * 0.05, rel=1e-12)


def test_crossing_flux_leaves_out_what_passes_beside_the_section():
    """Splash crossing the section's line above its end is not flux through the section."""
    dp, dt = 0.01, 0.1
    kw = dict(origin=(0.5, 0.0), along=np.array([0.0, 1.0]), downstream=np.array([1.0, 0.0]),
              band=0.3)
    drop_a = np.array([[0.45, 0.0, 0.5]])  # above the 0.2 m section
    drop_b = np.array([[0.55, 0.0, 0.5]])
    a = section_particles(_moving_layer(dp, 0.1, 0.0, 0.0, drop_a), **kw)
    b = section_particles(_moving_layer(dp, 0.1, 0.0, dt, drop_b), **kw)
    assert crossing_flux(a, b, length=0.2) == pytest.approx(0.0)
    assert crossing_flux(a, b, length=0.6) == pytest.approx(dp * dp / dt)
