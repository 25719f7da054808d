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
Named sea states.

The parameters a name of config/environment/sea_states.yaml sets, Froude-scaled.
"""

import os

from marine_dp.config.files import default_config, read_yaml
from marine_dp.config.schema import SCHEMAS
from marine_dp.core.errors import ConfigError


#: The keys a named sea state sets, and how Froude scaling scales each (power of lambda).
SEA_STATE_KEYS = {'wind.speed': -0.5, 'wind.gust_sigma': -0.5, 'waves.hs': -1.0,
                  'waves.tp': -0.5, 'waves.gamma': 0.0, 'current.speed': -0.5}


def sea_states_file():
    """Return the path of the installed (or source-tree) config/environment/sea_states.yaml."""
    return os.path.join(os.path.dirname(default_config()), 'environment', 'sea_states.yaml')


def named_sea_state(name, froude_scale=1.0):
    """
    Return the values of a named sea state, Froude-scaled by ``froude_scale``.

    Raises
    ------
    ConfigError
        ``environment.sea_state`` if the name is not in the table.

    """
    table = read_yaml(sea_states_file())
    if name not in table:
        raise ConfigError('environment.sea_state', f'{name!r} is not one of {sorted(table)}')
    return {key: float(value) * froude_scale ** SEA_STATE_KEYS[key]
            for key, value in table[name].items()}


def sea_values(p):
    """
    Return the vessel_sim parameters with a named sea state applied (a new dict).

    A sea state and an explicit value of one of the keys it sets conflict: refused.
    """
    name = p['environment.sea_state']
    if not name:
        return p
    defaults = {q.name: q.default for q in SCHEMAS['vessel_sim']}
    for key in SEA_STATE_KEYS:
        if p[key] != defaults[key]:
            raise ConfigError(key, f'is set by environment.sea_state {name!r}: give one or '
                                   'the other')
    return {**p, **named_sea_state(name, p['environment.froude_scale'])}
