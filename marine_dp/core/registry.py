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
The controllers ``dp_controller`` can run: each ``controller.type`` and what builds it.

The one module that knows every law, so that no law imports another's builder: the
paper's law (:mod:`~marine_dp.core.controller`) is under the baselines
(:mod:`~marine_dp.core.baselines`) and our reconstruction of Du et al. (2018)
(:mod:`~marine_dp.core.du2018`), which build on its terms, and all three are under this.
A new controller type is a builder here and a choice of ``controller.type``.
"""

from marine_dp.core.baselines import FixedBackstepping, NonlinearPID, PIDGains
from marine_dp.core.controller import AdaptiveController, Gains
from marine_dp.core.du2018 import Du2018, Du2018Gains
from marine_dp.core.errors import ConfigError


def _gains(params):
    return Gains(params['k1'], params['k2'], params['gamma'], params['psi'], params['psi_l'],
                 params['harmonics'], params['adaptation.output_gain'])


def _options(params):
    return dict(integration=params['discretisation.integration'],
                tau_uses=params['discretisation.tau_uses'],
                normalisation=params['adaptation.normalisation'],
                leakage=params['adaptation.leakage'],
                e_modification=params['adaptation.e_modification'])


def _du2018(params):
    """Build the reconstruction from validated ``dp_controller`` params (``du2018.*``)."""
    return Du2018(Du2018Gains(params['du2018.k1'], params['du2018.k2'], params['du2018.g'],
                              params['du2018.l'], params['du2018.q_alpha'],
                              params['du2018.q_kappa'], params['du2018.alpha_bound'],
                              params['du2018.kappa_bound']), params['theta0'])


def _paper(params):
    return AdaptiveController(_gains(params), params['theta0'], **_options(params))


def _backstepping(params):
    return FixedBackstepping(_gains(params), params['theta0'], **_options(params))


def _pid(params):
    return NonlinearPID(PIDGains(params['pid.kp'], params['pid.ki'], params['pid.kd'],
                                 params['pid.integral_limit']), params['theta0'])


#: ``controller.type`` -> the function that builds it of validated dp_controller params:
#: 'paper' the paper's adaptive law; 'backstepping' the same law without adaptation;
#: 'pid' the nonlinear PID; 'du2018' OUR RECONSTRUCTION of the paper's comparison
#: controller.
BUILDERS = {'paper': _paper, 'backstepping': _backstepping, 'pid': _pid,
            'du2018': _du2018}
#: The controllers ``dp_controller`` can run (``controller.type``).
CONTROLLER_TYPES = tuple(BUILDERS)


def make_controller(params):
    """
    Build the controller ``controller.type`` names from validated ``dp_controller`` params.

    Raises
    ------
    ConfigError
        ``controller.type`` if it is not one of :data:`CONTROLLER_TYPES`, or the first
        gain the controller refuses.

    """
    kind = params['controller.type']
    if kind not in BUILDERS:
        raise ConfigError('controller.type', f'{kind!r} is not one of {CONTROLLER_TYPES}')
    return BUILDERS[kind](params)
