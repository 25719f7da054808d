# Copyright 2026 marine_dp authors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The plant's RK4 step for N runs at once, compiled by numba from the single run's code.

:func:`plant_step_runs` advances every run of a batch by one step of
``model._plant_step``.  It runs the single run's own functions (``_plant_step``,
``_plant_stage``, ``_plant_rhs``, ``_hull_wrench``), looped over the runs by
``model._plant_step_runs``: each is compiled by numba's ``njit`` from its own code object,
the model functions it calls bound to their compiled forms.  So a batch and a single run
share one formula and its rounding: the same operations in the same order on IEEE doubles
(numba keeps them without fast math), and ``math.cos`` and ``math.sin`` of the same C
library.

numba caches the compiled code beside model.py (``cache=True``; where the package is not
writable, in the user's cache), keyed to model.py's own time stamp and size: the first
batch of a fresh install, or after a change to model.py, compiles it (about 2 s), later
processes load it.  The cache does not see this module: a change to :func:`_compiled`
needs model.py's entries in ``__pycache__`` (``model.*.nbi``, ``.nbc``) removed.
"""

import types

import numba
import numpy as np

from marine_dp.core import model


def _compiled(f, **calls):
    """Return ``f`` compiled by numba, the functions named in ``calls`` bound to those."""
    scope = dict(f.__globals__)
    scope.update(calls)
    twin = types.FunctionType(f.__code__, scope, f.__name__, f.__defaults__, f.__closure__)
    twin.__qualname__ = f.__qualname__
    return numba.njit(cache=True)(twin)


_hull_wrench = _compiled(model._hull_wrench)
_plant_rhs = _compiled(model._plant_rhs)
_plant_stage = _compiled(model._plant_stage, _hull_wrench=_hull_wrench, _plant_rhs=_plant_rhs)
_plant_step = _compiled(model._plant_step, _plant_stage=_plant_stage)
_step_runs = _compiled(model._plant_step_runs, _plant_step=_plant_step)


def plant_step_runs(x, tau, d, h, params, held):
    """
    Return every run's state after one RK4 step of the plant (``model._plant_step``).

    Parameters
    ----------
    x : numpy.ndarray, shape (6, N)
        The runs' states ``[x_n, y_e, psi, u, v, r]`` (m, m, rad; m/s, m/s, rad/s) at t.
        Not modified.
    tau : numpy.ndarray, shape (3, N)
        The wrenches held over the step (body FRD; N, N, N m).
    d : numpy.ndarray, shape (3, 3, N)
        The disturbance at t, t + h/2 and t + h (body FRD).
    h : float
        The step, s.
    params : VesselParameters
        M and D, shared by the runs.
    held : (tuple, numpy.ndarray) or None
        ``(hull, env)`` of a batch's sea (``BatchSea.begin_step``: the hull terms'
        constants and ``env`` (5, N)), None for the paper's plant alone.

    Returns
    -------
    numpy.ndarray, shape (6, N)

    """
    if held is None:
        hull, env = model.NO_HULL, np.zeros((5, x.shape[1]))
    else:
        hull, env = held
    return _step_runs(x, tau, d, float(h), params.M_inv_rows, params.M_inv_D_rows, hull, env)
