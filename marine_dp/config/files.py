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
ROS 2 params files.

Reading one, a scenario of several layered in order, the installed config/paper.yaml.
"""

import copy
import os
import sys

import yaml

from marine_dp.config.schema import SCHEMAS, validate
from marine_dp.core.errors import ConfigError


def paper_section(node):
    """Return ``{name: value}`` of ``node``'s section of the installed config/paper.yaml."""
    return load_params_file(default_config()).get(node, {})


def _flatten(prefix, tree, out):
    for key, value in tree.items():
        name = f'{prefix}.{key}' if prefix else str(key)
        if isinstance(value, dict):
            _flatten(name, value, out)
        else:
            out[name] = value
    return out


#: PyYAML's safe loader on libyaml's parser where PyYAML has it (the same documents and
#: values, several times faster: a scenario reads four or five files), else in Python.
SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)


#: The documents parsed, by the text they were parsed from (at most :data:`PARSED_MAX`).
_PARSED = {}
PARSED_MAX = 64


def read_yaml(path):
    """
    Return the YAML document of the file ``path`` (a new copy on every call).

    A text parsed before is not parsed again: a study of many runs reads the same few
    files for every run.

    Raises
    ------
    ConfigError
        Naming the file, if it cannot be read or is not YAML.

    """
    try:
        with open(path, encoding='utf-8') as f:
            text = f.read()
        if text not in _PARSED:
            doc = yaml.load(text, Loader=SAFE_LOADER)
            if len(_PARSED) >= PARSED_MAX:
                _PARSED.clear()
            _PARSED[text] = doc
    except OSError as exc:
        raise ConfigError(str(path), f'cannot be read ({exc.strerror})') from None
    except UnicodeDecodeError:
        raise ConfigError(str(path), 'is not UTF-8 text') from None
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), f'is not valid YAML ({exc})') from None
    return copy.deepcopy(_PARSED[text])


def load_params_file(path):
    """
    Read a ROS 2 params file into ``{node_name: {dotted_param: value}}``.

    Accepts ``node_name: ros__parameters: {...}`` sections (nested keys become dotted
    names, as ROS 2 does) and the wildcard ``/**``, whose parameters every section
    inherits.  A leading ``/`` of a node name is dropped.

    Raises
    ------
    ConfigError
        If the file is not a params file.

    """
    doc = read_yaml(path)
    if not isinstance(doc, dict):
        raise ConfigError(str(path), 'is not a ROS 2 params file (no node sections)')
    sections = {}
    for node, body in doc.items():
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ConfigError(f'{path}: {node}', 'section has no ros__parameters')
        params = body['ros__parameters'] or {}
        sections[str(node).lstrip('/') or '**'] = _flatten('', params, {})
    wildcard = sections.pop('**', {})
    return {node: {**wildcard, **params} for node, params in sections.items()}


def load_scenario(path):
    """
    Load and validate a params file (or a list of them) for the offline run.

    Several files merge as ``--params-file`` given several times does: a later file's
    value of a node's parameter replaces an earlier one's (a vessel file, then a
    controller file, then a sea).

    Returns
    -------
    dict
        ``{node: validated_params}`` for every node in :data:`SCHEMAS`; a section absent
        from the files takes its defaults, but one whose schema has required parameters
        (the state estimator's model and bias) is left out: a command that runs that node
        refuses the files, naming the section (:func:`section`).

    """
    paths = [path] if isinstance(path, (str, os.PathLike)) else list(path)
    sections = {}
    for one in paths:
        for node, values in load_params_file(one).items():
            sections[node] = {**sections.get(node, {}), **values}
    unknown = sorted(set(sections) - set(SCHEMAS))
    if unknown:
        raise ConfigError(unknown[0], f'unknown section in {path} (known: {sorted(SCHEMAS)})')
    out = {}
    for node, schema in SCHEMAS.items():
        if node not in sections and any(p.required for p in schema):
            continue
        out[node] = validate(node, sections.get(node, {}))
    return out


def section(sections, node, why):
    """
    Return the validated section ``node`` of :func:`load_scenario`'s ``sections``.

    Raises
    ------
    ConfigError
        If the params files have no such section; ``why`` says what needs it.

    """
    if node not in sections:
        raise ConfigError(node, f'no {node} section in the params files, and {why}')
    return sections[node]


def default_config():
    """Return the path of the installed (or source-tree) config/paper.yaml."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [os.path.join(here, '..', '..', 'config', 'paper.yaml')]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(os.path.join(get_package_share_directory('marine_dp'), 'config',
                                       'paper.yaml'))
    except Exception:  # noqa: B902 - no ament index (plain pip install): use the source tree
        pass
    for path in candidates:
        if os.path.exists(path):
            return os.path.normpath(path)
    share = os.path.join(sys.prefix, 'share', 'marine_dp', 'config', 'paper.yaml')
    return share
