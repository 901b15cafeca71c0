"""Geometry of the stepped-spillway templates (``ucchute``, ``steppedspillway``), 2-D x-z.

Layout, upstream to downstream (x grows downstream, the chute toe is at z = 0)::

    inlet | approach reservoir | weir face | broad crest | N steps | downstream channel | outlet
    -dp/2   bed z_b = z_c - P      x = x_w     x_w..x_c      h x l     x_N..x_out           zone

* the crest is at ``z_c = N h``; step k (1..N) drops h at ``x_c + (k-1) l`` and its tread ends at
  the step edge (outer corner) ``(x_c + k l, z_c - k h)``;
* the inlet zone (``<special><inout>``) is the vertical line ``x = -dp/2`` from the reservoir bed
  to ``zsurf = z_c + 1.5 dc`` (snapped to the lattice), feeding the unit discharge q as
  ``v = q / (zsurf - z_b)`` with hydrostatic density; 1.5 dc is the upstream head of a broad-crested
  weir at critical flow (dc = (q^2/g)^(1/3), Henderson 1966 section 2.3), so the reservoir starts
  full to the level it keeps in steady flow;
* ``prefill = "cavities"``: still water fills each step cavity, the polygon between the step
  profile and the pseudo-bottom (crest end to the last step edge), so the chute does not spend
  the first n l h / (2 q) seconds filling them from the inflow;
* downstream either an outlet zone (``downstream = "outlet"``: converts the fluid reaching it,
  extrapolated velocity and density, free zsurf; it starts empty) or a stilling basin
  (``"basin"``: an end wall of height ``basin_wall``);
* ``two_phase``: a lid (and the basin's end wall) close the channel and every void node
  above the water, up to the back of the outlet buffer, is air (``fillbox`` void flood fill
  with the air mk; ``xmlcase.phases``); an air inlet zone above the water inlet supplies air
  at the inlet velocity and takes back what the flow does not carry, and the outlet reaches
  up to the lid (no end wall behind it). The lid is
  ``max(0.15 m, 3 dc)`` above the inlet level over the reservoir and the crest; ``air_lid =
  "chute"`` (default) runs it parallel to the pseudo-bottom over the steps at that height above
  the crest, so the air is a band over the flow ("horizontal": one level over everything).

The reservoir bed z_b is snapped to the lattice (origin 0: the weir height is ``weir_height``
within dp/2), so the inlet and outlet buffer rows continue the lattice.

:func:`spillway_json` gives the ``measuretool -spillway`` geometry (``postproc/spillway.py``):
the step edges (outer corners, step 1 first; the last one lies on the downstream bed), section
1-1 vertical in the middle of the reservoir, section 2-2 normal to the chute at the last step
edge, the crest level and the toe datum (z = 0).
"""

from __future__ import annotations

import math
from typing import Any

G = 9.81


class SpillwayParamError(ValueError):
    """An impossible spillway parameter (``param`` names it)."""

    def __init__(self, param: str, message: str) -> None:
        self.param = param
        super().__init__(message)


def _snap(v: float, dp: float) -> float:
    return round(v / dp) * dp


def geometry(*, dp: float, q: float, n_steps: int, step_h: float, step_l: float,
             weir_length: float, weir_height: float, approach_length: float,
             downstream_length: float, inlet_layers: int, downstream: str, basin_wall: float,
             two_phase: bool, gravity: float = G, names: dict[str, str] | None = None,
             air_lid: str = "chute", prefill: str = "none") -> dict[str, Any]:
    """All coordinates the spillway case template draws (see the module docstring).

    ``names`` maps the geometric quantities (``dp``, ``step_h``, ``step_l``, ``q``, ...) to the
    template parameter that sets them, for error messages.

    Raises
    ------
    SpillwayParamError
        A step lower or shorter than 3 dp, a weir lower than 3 dp, q <= 0, ...
    """
    nm = {"dp": "dp", "step_h": "dp", "step_l": "dp", "q": "q", **(names or {})}
    if q <= 0:
        raise SpillwayParamError(nm["q"], f"unit discharge q={q:g} m^2/s must be > 0")
    if step_h < 3 * dp:
        raise SpillwayParamError(nm["step_h"], f"step height {step_h:.4g} m is lower than 3 dp "
                                 f"= {3 * dp:.4g} m (a step needs at least 3 particle rows)")
    if step_l < 3 * dp:
        raise SpillwayParamError(nm["step_l"], f"step length {step_l:.4g} m is shorter than "
                                 f"3 dp = {3 * dp:.4g} m")
    if weir_height < 3 * dp:
        raise SpillwayParamError("weir_height", f"weir height {weir_height:g} m is lower than "
                                 f"3 dp = {3 * dp:.4g} m")
    for key, val in (("weir_length", weir_length), ("approach_length", approach_length),
                     ("downstream_length", downstream_length)):
        if val < 5 * dp:
            raise SpillwayParamError(key, f"{key}={val:g} m is shorter than 5 dp = "
                                     f"{5 * dp:.4g} m")
    dc = (q * q / gravity) ** (1.0 / 3.0)
    z_c = n_steps * step_h
    z_b = _snap(z_c - weir_height, dp)
    depth_rows = round((z_c + 1.5 * dc - z_b) / dp)
    zsurf = z_b + depth_rows * dp
    if zsurf - z_c < 2 * dp:
        raise SpillwayParamError(nm["q"], f"the head over the weir 1.5 dc = {1.5 * dc:.4g} m is "
                                 f"below 2 dp = {2 * dp:.4g} m: raise q or lower dp")
    width = inlet_layers * dp
    x_in = -0.5 * dp
    x_lw = -(inlet_layers + 1) * dp  # wall behind the inlet buffer
    x_w = approach_length
    x_c = x_w + weir_length
    edges = [(x_c + k * step_l, z_c - k * step_h) for k in range(1, n_steps + 1)]
    x_n = edges[-1][0]
    x_end = x_n + downstream_length
    x_out = _snap(x_end, dp) + 0.5 * dp
    lid = zsurf + max(0.15, 3 * dc)
    top = lid + 3 * dp
    # bed profile: reservoir bed, weir face, crest, the steps, the downstream channel
    prof = [(x_lw, z_b), (x_w, z_b), (x_w, z_c), (x_c, z_c)]
    for k in range(1, n_steps + 1):
        prof.append((x_c + (k - 1) * step_l, z_c - k * step_h))
        prof.append(edges[k - 1])
    x_right = x_out + width + dp if downstream == "outlet" else x_end
    prof.append((x_right, 0.0))
    # prefill "cavities": the polygon between the step profile and the pseudo-bottom (the
    # straight line from the crest end through every step edge), still water at t = 0. The
    # inflow alone needs n l h / (2 q) to fill the cavities (2.2 s for Q22) before any water
    # leaves the chute foot; the steady state does not depend on the start.
    cavities = prof[3:3 + 2 * n_steps + 1] if prefill == "cavities" else []
    out_h = max(4 * dc, 8 * dp)
    # two-phase lid: horizontal, or ("chute") parallel to the pseudo-bottom over the steps at
    # the height it has over the crest, which keeps the air a band over the flow
    x_r = x_end if downstream == "basin" else x_right
    if air_lid == "chute":
        off = lid - z_c
        lid_pts = [(x_lw, lid), (x_c, lid), (x_n, edges[-1][1] + off), (x_r, edges[-1][1] + off)]
    else:
        lid_pts = [(x_lw, lid), (x_r, lid)]
    back_top = lid if two_phase else zsurf + 0.5 * (lid - zsurf)
    walls = [[(x_lw, z_b), (x_lw, back_top)]]
    if downstream == "basin":
        walls.append([(x_end, 0.0), (x_end, lid_pts[-1][1] if two_phase else basin_wall)])
    elif two_phase:
        # No end wall behind the outlet (its buffer would compress one within the kernel
        # support for good): the outlet reaches up to the lid and takes water and air out.
        out_h = lid_pts[-1][1] - dp
    if two_phase:
        walls += [[a, b] for a, b in zip(lid_pts[:-1], lid_pts[1:], strict=True)]
    return {
        "dp": dp, "dc": dc, "z_crest": z_c, "z_bed": z_b, "zsurf": zsurf, "inlet_depth":
        zsurf - z_b, "x_in": x_in, "x_weir": x_w, "x_crest_end": x_c, "x_end": x_end,
        "x_out": x_out, "outlet_top": out_h,
        # the inlet zone reaches up to the back wall's top in single phase, so that water
        # rising above zsurf near the inlet and spilling back over the buffer is taken out
        # (inputtreatment 2) instead of landing on the kinematic buffer (measured: a 9 %
        # density spike at the inlet's top corner, 60 deg spillway at dp 0.02, t = 0.70 s);
        # with air the air inlet zone sits above zsurf
        "inlet_top": zsurf if two_phase else back_top - 0.5 * dp,
        "width": width, "profile": prof, "walls": walls, "cavities": cavities, "edges": edges,
        "lid": lid,
        "pointmin": (x_lw - 3 * dp, 0.0, -3 * dp),
        "pointmax": (x_right + 3 * dp, 0.0, top + 0.2),
        "air_seed": (0.5 * (x_w + x_c), 0.5 * (zsurf + lid) if two_phase else 0.0),
        # the air fill ends with the outlet buffer (no end wall there)
        "air_xmax": x_out + width if downstream == "outlet" else x_right + 3 * dp,
        # c0 from the whole drop (DualSPHysics: c0 = coefsound sqrt(g hswl)): the flow at the
        # toe approaches sqrt(2 g (z_c + 1.5 dc)), so the reservoir depth would give too low c0
        "hswl": zsurf,
    }


def spillway_json(geo: dict[str, Any], q: float) -> dict[str, Any]:
    """The ``measuretool -spillway`` geometry of :func:`geometry`'s spillway."""
    dc, dp = geo["dc"], geo["dp"]
    ymax = max(0.15, 4.0 * dc)
    return {
        "edges": [[round(x, 12), round(z, 12)] for x, z in geo["edges"]],
        "ymax": ymax,
        "dy": min(0.002, dp / 4.0),
        "y": 0.0,
        "q": q,
        "crest_z": geo["z_crest"],
        "section1": {"x": 0.5 * geo["x_weir"], "zbed": geo["z_bed"],
                     "ztop": geo["lid"]},
        "section2": {"x": geo["edges"][-1][0], "zbed": geo["edges"][-1][1], "length": ymax},
        "datum_z": geo["edges"][-1][1],
    }


def ucchute(values: dict[str, Any]) -> dict[str, Any]:
    """Derived values of the ``ucchute`` template (fixed UQ geometry: 10 steps 0.10 x 0.25 m)."""
    return _derive(values, n_steps=10, step_h=0.10, step_l=0.25, weir_length=0.60,
                   names={"step_h": "dp", "step_l": "dp"})


def stepped(values: dict[str, Any]) -> dict[str, Any]:
    """Derived values of ``steppedspillway``: N steps on slope alpha under a fixed height."""
    alpha = values["alpha"]
    if not 0.0 < alpha < 90.0:
        raise SpillwayParamError("alpha", f"slope alpha={alpha:g} deg must be in (0, 90)")
    h = values["chute_height"] / values["N"]
    step_l = h / math.tan(math.radians(alpha))
    return _derive(values, n_steps=values["N"], step_h=h, step_l=step_l,
                   weir_length=values["weir_length"],
                   names={"step_h": "N", "step_l": "alpha"})


def _derive(values, *, n_steps, step_h, step_l, weir_length, names):
    geo = geometry(dp=values["dp"], q=values["q"], n_steps=n_steps, step_h=step_h,
                   step_l=step_l, weir_length=weir_length, weir_height=values["weir_height"],
                   approach_length=values["approach_length"],
                   downstream_length=values["downstream_length"],
                   inlet_layers=values["inlet_layers"], downstream=values["downstream"],
                   basin_wall=values["basin_wall"], two_phase=values["two_phase"],
                   gravity=values["gravity"], names=names, air_lid=values["air_lid"],
                   prefill=values["prefill"])
    geo["n_steps"] = n_steps
    geo["step_h"] = step_h
    geo["step_l"] = step_l
    return {"geo": geo, "spillway": spillway_json(geo, values["q"])}


def channel(values: dict[str, Any]) -> dict[str, Any]:
    """Derived values of the ``channel`` template: a flat 2-D channel of length L with water of
    depth d (snapped to the lattice), an inlet imposing q at x = -dp/2 and an outlet at x = L.

    With ``two_phase`` a lid at 2 d closes the channel, the voids under it are air, an air
    zone above the water inlet supplies the air the flow drags away and the outlet takes water
    and air out up to the lid.

    The spillway JSON puts section 1-1 (vertical, its q1 is the discharge ``measuretool``
    reports) in the middle of the channel and two "step edges" on the bed at L/3 and 2L/3.
    """
    dp, q, depth, length = values["dp"], values["q"], values["depth"], values["length"]
    if q <= 0:
        raise SpillwayParamError("q", f"unit discharge q={q:g} m^2/s must be > 0")
    rows = round(depth / dp)
    if rows < 3:
        raise SpillwayParamError("depth", f"depth {depth:g} m holds fewer than 3 particle rows "
                                 f"at dp={dp:g}")
    if length < 20 * dp:
        raise SpillwayParamError("length", f"length {length:g} m is shorter than 20 dp")
    d = rows * dp
    layers = values["inlet_layers"]
    width = layers * dp
    x_lw = -(layers + 1) * dp
    x_out = _snap(length, dp) + 0.5 * dp
    x_right = x_out + width + dp
    top = 3 * d
    walls = [[(x_lw, 0.0), (x_lw, 2 * d)]]
    if values.get("two_phase"):
        # closed channel: a lid at 2 d; no end wall, the outlet reaches the lid (an end wall
        # right behind an outlet buffer is compressed by it for good)
        walls += [[(x_lw, 2 * d), (x_right, 2 * d)]]
    geo = {"dp": dp, "depth": d, "velocity": q / d, "x_in": -0.5 * dp, "x_out": x_out,
           "length": length, "profile": [(x_lw, 0.0), (x_right, 0.0)], "walls": walls,
           "lid": 2 * d, "air_seed": (0.5 * length, 1.5 * d), "air_xmax": x_out + width,
           "pointmin": (x_lw - 3 * dp, 0.0, -3 * dp), "pointmax": (x_right + 3 * dp, 0.0, top)}
    spill = {"edges": [[length / 3.0, 0.0], [2.0 * length / 3.0, 0.0]], "ymax": 2 * d,
             "dy": min(0.002, dp / 4.0), "y": 0.0, "q": q, "crest_z": 0.0,
             "section1": {"x": 0.5 * length, "zbed": 0.0, "ztop": 2 * d},
             "section2": {"x": 0.75 * length, "zbed": 0.0, "length": 2 * d, "alpha_deg": 0.0},
             "datum_z": 0.0}
    return {"geo": geo, "spillway": spill}
