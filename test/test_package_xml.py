"""package.xml declares every package the code imports: rosdep keys, or pip in a comment."""

import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROS_NAMES = {'rclpy', 'rcl_interfaces', 'ament_index_python', 'builtin_interfaces', 'launch',
             'launch_ros',
             'rosidl_runtime_py', 'rosidl_adapter', 'rosidl_parser'}
#: Python imports and their rosdep keys.
PYTHON_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm'}
#: Python imports without a rosdep key and their pip names (package.xml says so).
PIP_ONLY = {'daqp': 'daqp', 'mcap': 'mcap', 'mcap_ros2': 'mcap-ros2-support',
            'rosbags': 'rosbags', 'distributed': 'distributed', 'numba': 'numba'}


def top_level_imports():
    names = set()
    for path in (ROOT / 'marine_dp').rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names |= {a.name.split('.')[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names.add(node.module.split('.')[0])
    return names


def is_ros(name):
    return name in ROS_NAMES or name.endswith(('_msgs', '_interfaces'))


def test_every_imported_ros_package_is_an_exec_depend():
    declared = {e.text for e in ET.parse(ROOT / 'package.xml').getroot().iter('exec_depend')}
    imports = top_level_imports()
    ros = {n for n in imports if is_ros(n)}
    assert {'rclpy', 'nav_msgs', 'geometry_msgs'} <= ros  # the scan sees the nodes' imports
    assert sorted(ros - declared) == []
    python = {PYTHON_KEYS[n] for n in imports if n in PYTHON_KEYS}
    assert sorted(python - declared) == []


def test_every_other_import_is_pip_only_and_said_so():
    # Every third-party import is a ROS package, has a rosdep key (above), or is pip only:
    # then package.xml's comment names it and setup.py installs it (or offers it as an extra).
    imports = top_level_imports() - set(sys.stdlib_module_names) - {'marine_dp'}
    others = {n for n in imports if not is_ros(n) and n not in PYTHON_KEYS}
    assert sorted(others - set(PIP_ONLY)) == []
    assert 'daqp' in others  # the default allocation solver is among them
    xml = (ROOT / 'package.xml').read_text()
    comments = ' '.join(re.findall(r'<!--(.*?)-->', xml, re.S))
    setup = (ROOT / 'setup.py').read_text()
    for name in others:
        assert re.search(rf'\b{re.escape(PIP_ONLY[name])}\b', comments), PIP_ONLY[name]
        assert f"'{PIP_ONLY[name]}'" in setup, PIP_ONLY[name]
