"""The physics source compiled for the GPU: every term of ``solver.terms`` and
``solver.kernels`` as an inlined ``numba.cuda`` device function.

The GPU counterpart of ``solver.cpu_terms``: each device function's ``py_func`` *is* the
function of ``solver.terms`` / ``solver.kernels`` (tested), so the CPU and GPU kernels evaluate
the same formulas. The kernels of ``solver.cuda_kernels`` call them as module globals.

Importing this module imports ``numba.cuda``, which needs no GPU: without one, kernels can only
run under Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``), which runs each device
function as the plain Python function it was made from.
"""

from __future__ import annotations

from numba import cuda

import solver.jitcache  # noqa: F401  (solver kernels' cache key; before any kernel)
from solver import exclusion as _x
from solver import kernels as _k
from solver import terms as _t
from solver import zone_terms as _z

_device = cuda.jit(device=True, inline=True)

wendland_w = _device(_k.wendland_w)
wendland_f = _device(_k.wendland_f)
wendland_f_inside = _device(_k.wendland_f_inside)
cubic_w = _device(_k.cubic_w)
cubic_f = _device(_k.cubic_f)

pair_reciprocals = _device(_t.pair_reciprocals)
pressure_term = _device(_t.pressure_term)
tensile_coefficient = _device(_t.tensile_coefficient)
tensile_term = _device(_t.tensile_term)
artificial_viscosity = _device(_t.artificial_viscosity)
laminar_viscosity = _device(_t.laminar_viscosity)
continuity_term = _device(_t.continuity_term)
ddt_molteni = _device(_t.ddt_molteni)
hydrostatic_density_difference = _device(_t.hydrostatic_density_difference)
ddt_fourtakas = _device(_t.ddt_fourtakas)
binomial_coefficients = _device(_t.binomial_coefficients)
tait_pressure = _device(_t.tait_pressure)
two_phase_pressure = _device(_t.two_phase_pressure)
interface_pressure = _device(_t.interface_pressure)
dbc_density = _device(_t.dbc_density)
fluid_stays = _device(_x.fluid_stays)
flag_fluid = _device(_x.flag_fluid)
flag_boundary = _device(_x.flag_boundary)
zone_distance = _device(_z.zone_distance)
in_zone_extent = _device(_z.in_zone_extent)
near_zone = _device(_z.near_zone)
hydrostatic_zone_density = _device(_z.hydrostatic_zone_density)
exchange_action = _device(_z.exchange_action)
spawn_buffer = _device(_z.spawn_buffer)
ghost_node = _device(_z.ghost_node)
impose_buffer = _device(_z.impose_buffer)
move_buffer = _device(_z.move_buffer)


def _source(name):
    """The plain-Python function a compiled term was made from."""
    for mod in (_t, _x, _z):
        if hasattr(mod, name):
            return getattr(mod, name)
    return getattr(_k, name)


#: name -> (device function, source) of every term, for the one-physics-source test
COMPILED = {name: (obj, _source(name))
            for name, obj in list(globals().items())
            if hasattr(obj, "py_func") and not name.startswith("_")}
