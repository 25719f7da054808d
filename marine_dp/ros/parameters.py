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
Declared parameters.

The schema's descriptors, the declaration at start, and checked changes.
"""

from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)

from marine_dp.core.errors import ConfigError
from marine_dp.config.files import default_config, paper_section
from marine_dp.config.schema import SCHEMAS, unknown_message, validate
from marine_dp.ros import rclpy_private


def descriptor(p):
    """Return the ParameterDescriptor of a schema Param."""
    d = ParameterDescriptor(description=p.description, read_only=p.read_only,
                            dynamic_typing=True)
    d.additional_constraints = '; '.join((['required'] if p.required else []) + p.constraints)
    lo = p.low if p.low is not None else (0.0 if p.positive else None)
    if p.kind == 'double' and lo is not None:
        d.floating_point_range = [FloatingPointRange(
            from_value=float(lo), to_value=float(p.high) if p.high is not None else 1e300,
            step=0.0)]
    elif p.kind == 'integer' and lo is not None and p.high is not None:
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(p.high), step=1)]
    return d


#: Parameters that rclpy itself gives every node (not the schema's).
RCLPY_PARAMETERS = ('use_sim_time', 'start_type_description_service')


def declare_schema(node, schema):
    """
    Declare every parameter of ``SCHEMAS[schema]`` on ``node``; return them validated.

    With no parameter of the schema given at all (``ros2 run marine_dp dp_controller``
    alone), the values are the installed config/paper.yaml's section for ``schema``, and
    the node's first log line says so.  Otherwise a required parameter that is not
    given, or an override that names no parameter of the node (a typo such as
    ``-p harmonic:=3``), stops the node naming it.

    Raises
    ------
    ConfigError
        If a value given at start (a params file, ``-p``, parameter_overrides) is bad,
        names no parameter, or a required one is missing.

    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    entries = SCHEMAS[schema]
    names = {p.name for p in entries}
    given = rclpy_private.parameter_override_names(node)
    unknown = sorted(n for n in given - names - set(RCLPY_PARAMETERS)
                     if not n.startswith('qos_overrides.'))
    if unknown:
        raise ConfigError(unknown[0], f'not a parameter of {node.get_name()}: '
                                      + unknown_message(unknown[0], names))
    fallback = {}
    if not given & names and any(p.required for p in entries):
        fallback = paper_section(schema)
        node.get_logger().info(f'no parameters given: using {default_config()} (the '
                               "paper's Section 5); pass --params-file for your vessel")
    values = {}
    for p in entries:
        default = fallback.get(p.name, p.default)
        if isinstance(default, list) and p.kind == 'double_array':
            default = [float(v) for v in default]
        try:
            values[p.name] = node.declare_parameter(p.name, default, descriptor(p)).value
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ConfigError(p.name, f'refused by rclpy ({exc})') from None
    out = validate(schema, values)
    if out.get('time_mode') == 'lockstep' and node.get_parameter('use_sim_time').value:
        # Lockstep runs on the messages' stamps: rclpy's /clock subscription would only
        # cost a callback a step (the installed files set use_sim_time for real time).
        from rclpy.parameter import Parameter
        node.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        node.get_logger().debug('lockstep: on the stamps, use_sim_time off')
    return out


class ParameterGuard:
    """
    Validate run-time parameter changes against the schema and a deeper check.

    ``check(merged_values)`` builds whatever the node would build from the new values
    (gains, a reference, ...) and raises ConfigError if that fails; ``apply(merged,
    built)`` is called after the change is accepted.  An invalid change is refused with
    the reason and leaves the node untouched.
    """

    def __init__(self, node, schema, values, check, apply):
        self.node, self.schema, self.values = node, schema, values
        self._check, self._apply = check, apply
        self._pending = None
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)

    def _on_set(self, params):
        merged = dict(self.values)
        names = {p.name for p in SCHEMAS[self.schema]}
        ours = [param for param in params if param.name in names]
        if not ours:  # use_sim_time, the qos_overrides.* a publisher declares: rclpy's own
            self._pending = None
            return SetParametersResult(successful=True)
        for param in ours:
            merged[param.name] = param.value
        try:
            merged = validate(self.schema, merged)
            built = self._check(merged)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = (merged, built)
        return SetParametersResult(successful=True)

    def _on_post_set(self, params):
        if self._pending is None:
            return
        merged, built = self._pending
        self._pending = None
        self.values.clear()
        self.values.update(merged)
        self._apply(merged, built)
