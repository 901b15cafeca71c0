"""The physics source compiled for the CPU: every term of ``solver.terms`` and
``solver.kernels`` (and the zone rules of ``solver.zone_terms``) as an inlined
``numba.njit`` function.

Each compiled term's ``py_func`` *is* the function of ``solver.terms`` / ``solver.kernels``
(tested), so the CPU and GPU backends cannot drift apart. These are module-level jitted
functions that the kernels call as globals (never captured in a closure or passed as an
argument, which would defeat Numba's disk cache: ``model-codebases.md`` section 3).
"""

from __future__ import annotations

from numba import njit

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any @njit)
from solver import exclusion as _x
from solver import kernels as _k
from solver import terms as _t
from solver import zone_terms as _z

_inline = njit(inline="always", cache=True)

wendland_w = _inline(_k.wendland_w)
wendland_f = _inline(_k.wendland_f)
wendland_f_inside = _inline(_k.wendland_f_inside)
cubic_w = _inline(_k.cubic_w)
cubic_f = _inline(_k.cubic_f)

pair_reciprocals = _inline(_t.pair_reciprocals)
pressure_term = _inline(_t.pressure_term)
tensile_coefficient = _inline(_t.tensile_coefficient)
tensile_term = _inline(_t.tensile_term)
artificial_viscosity = _inline(_t.artificial_viscosity)
laminar_viscosity = _inline(_t.laminar_viscosity)
continuity_term = _inline(_t.continuity_term)
ddt_molteni = _inline(_t.ddt_molteni)
hydrostatic_density_difference = _inline(_t.hydrostatic_density_difference)
ddt_fourtakas = _inline(_t.ddt_fourtakas)
binomial_coefficients = _inline(_t.binomial_coefficients)
tait_pressure = _inline(_t.tait_pressure)
two_phase_pressure = _inline(_t.two_phase_pressure)
interface_pressure = _inline(_t.interface_pressure)
dbc_density = _inline(_t.dbc_density)
fluid_stays = _inline(_x.fluid_stays)
flag_fluid = _inline(_x.flag_fluid)
flag_boundary = _inline(_x.flag_boundary)
zone_distance = _inline(_z.zone_distance)
in_zone_extent = _inline(_z.in_zone_extent)
near_zone = _inline(_z.near_zone)
hydrostatic_zone_density = _inline(_z.hydrostatic_zone_density)
exchange_action = _inline(_z.exchange_action)
spawn_buffer = _inline(_z.spawn_buffer)
ghost_node = _inline(_z.ghost_node)
impose_buffer = _inline(_z.impose_buffer)
move_buffer = _inline(_z.move_buffer)


def _source(name):
    """The plain-Python function a compiled term was made from."""
    for mod in (_t, _x, _z):
        if hasattr(mod, name):
            return getattr(mod, name)
    return getattr(_k, name)


#: name -> (compiled, source) of every term, for the one-physics-source test
COMPILED = {name: (obj, _source(name))
            for name, obj in list(globals().items()) if hasattr(obj, "py_func")}
