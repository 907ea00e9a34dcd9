"""The shipped YAML files match the nodes' declared parameters; safety values are read_only."""
from pathlib import Path

import pytest
import yaml
from rclpy.parameter import Parameter

from headchair_control.core import ControlError
from headchair_control.dynamic_node import DynamicNode
from headchair_control.kinematic_node import KinematicNode

CONFIG = Path(__file__).resolve().parents[1] / 'config'


@pytest.mark.parametrize('cls, name', [(KinematicNode, 'kinematic_node'),
                                       (DynamicNode, 'dynamic_node')])
def test_yaml_matches_declared_parameters_and_all_are_read_only(ros_context, cls, name):
    """Every YAML key is declared with a description and read_only, and vice versa.

    The YAML's value is the declared default, so a node started without the file behaves the same.
    """
    values = yaml.safe_load((CONFIG / f'{name}.yaml').read_text())[f'/**/{name}']['ros__parameters']
    node = cls(context=ros_context)
    try:
        declared = set(node._parameters) - {'use_sim_time', 'start_type_description_service'}
        assert declared == set(values)
        for key, value in values.items():
            desc = node.describe_parameter(key)
            assert desc.read_only and desc.description, key
            assert node.get_parameter(key).value == pytest.approx(value), key
        result = node.set_parameters([Parameter('max_linear_velocity' if name == 'dynamic_node'
                                                else 'v', value=0.5)])[0]
        assert not result.successful
    finally:
        node.destroy_node()


def test_inconsistent_parameters_refuse_to_start(ros_context):
    """alpha_stop above alpha_go (noise would toggle motion) stops the node from starting."""
    with pytest.raises(ControlError, match='alpha_stop'):
        KinematicNode(context=ros_context, parameter_overrides=[
            Parameter('alpha_go', value=0.02), Parameter('alpha_stop', value=0.05)])


def test_out_of_range_parameter_refused(ros_context):
    """A deceleration limit outside its descriptor range is refused by rclpy at declaration."""
    from rclpy.exceptions import InvalidParameterValueException
    with pytest.raises(InvalidParameterValueException):
        DynamicNode(context=ros_context, parameter_overrides=[
            Parameter('max_linear_deceleration', value=50.0)])
