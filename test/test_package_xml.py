"""package.xml declares every ROS package the code imports (and the Python ones it can)."""

import ast
import pathlib
import xml.etree.ElementTree as ET

ROOT = pathlib.Path(__file__).resolve().parent.parent
ROS_NAMES = {'rclpy', 'rcl_interfaces', 'ament_index_python', 'builtin_interfaces',
             'rosidl_runtime_py', 'rosidl_adapter', 'rosidl_parser'}
#: Python imports and their rosdep keys.
PYTHON_KEYS = {'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'yaml': 'python3-yaml',
               'matplotlib': 'python3-matplotlib', 'tqdm': 'python3-tqdm'}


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
