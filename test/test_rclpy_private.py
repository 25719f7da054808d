"""The rclpy internals marine_dp/ros/rclpy_private.py relies on are still there."""

import inspect

from marine_dp.ros import rclpy_private
from rclpy.executors import Executor
from rclpy.parameter import Parameter


def test_a_node_keeps_its_overrides_where_parameter_override_names_reads_them(ros_context):
    import rclpy
    node = rclpy.create_node('overridden', context=ros_context, parameter_overrides=[
        Parameter('harmonic', value=3), Parameter('k1', value=[1.0, 2.0, 3.0])])
    try:
        assert isinstance(node._parameter_overrides, dict)
        assert rclpy_private.parameter_override_names(node) == {'harmonic', 'k1'}
    finally:
        node.destroy_node()


def test_an_executor_still_sets_sigint_gc_in_init_and_reads_it_in_del():
    # If rclpy's __del__ stops reading _sigint_gc (or __init__ sets it before anything can
    # raise), tolerate_half_built_executors is no longer needed.
    assert '_sigint_gc' in inspect.getsource(Executor.__init__)
    assert '_sigint_gc' in inspect.getsource(Executor.__del__)
    rclpy_private.tolerate_half_built_executors()
    half = Executor.__new__(Executor)  # as a __init__ that raised leaves it
    assert half._sigint_gc is None
