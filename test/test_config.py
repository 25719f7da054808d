"""Params files and their validation: every error names the key and the problem."""

import glob
import os
import subprocess
import sys
import textwrap

from marine_dp.core.errors import ConfigError
from marine_dp.config.files import load_params_file, load_scenario
from marine_dp.config.schema import SCHEMAS, validate
from marine_dp.core.simulation import Scenario
import pytest
import yaml


def write(tmp_path, text):
    path = tmp_path / 'params.yaml'
    path.write_text(textwrap.dedent(text))
    return str(path)


def test_paper_file_loads_with_every_section(paper_config):
    sections = load_scenario(paper_config)
    assert set(sections) == set(SCHEMAS)
    assert sections['dp_controller']['harmonics'] == 5
    assert sections['vessel_sim']['mass_matrix'][4] == 2.0575


def test_nested_keys_become_dotted_and_wildcard_applies(tmp_path):
    path = write(tmp_path, '''
        /**:
          ros__parameters:
            frame_convention: ned
        /vessel_sim:
          ros__parameters:
            disturbance:
              type: constant
              bias: [1.0, 0.0, 0.0]
        ''')
    sections = load_params_file(path)
    assert sections['vessel_sim'] == {'frame_convention': 'ned', 'disturbance.type': 'constant',
                                      'disturbance.bias': [1.0, 0.0, 0.0]}


@pytest.mark.parametrize('node, values, key, words', [
    ('dp_controller', {'k1': [1.0, 2.0]}, 'k1', '3 entries'),
    ('dp_controller', {'k1': [1.0, -2.0, 1.0]}, 'k1', 'positive'),
    ('dp_controller', {'harmonics': -1}, 'harmonics', '>= 0'),
    ('dp_controller', {'harmonics': 2.0}, 'harmonics', 'integer'),
    ('dp_controller', {'gamma': [1.0] * 8 + [float('nan')]}, 'gamma', 'finite'),
    ('dp_controller', {'discretisation.tau_uses': 'sometimes'}, 'discretisation.tau_uses',
     'not one of'),
    ('dp_controller', {'kp': 1.0}, 'dp_controller.kp', 'no such parameter'),
    ('dp_controller', {'harmonic': 3}, 'dp_controller.harmonic', "did you mean 'harmonics'"),
    ('vessel_sim', {'initial_eta': [1.0, 2.0]}, 'initial_eta', '3 entries'),
    ('vessel_sim', {'integration_step': 0.0}, 'integration_step', 'positive'),
    ('trajectory', {'reference.type': 'lissajous'}, 'reference.type', 'not one of'),
])
def test_bad_values_name_the_key(node, values, key, words):
    with pytest.raises(ConfigError, match=words) as info:
        validate(node, values)
    assert info.value.name == key


@pytest.mark.parametrize('section, body, key, words', [
    ('dp_controller', 'k2: [1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]', 'k2',
     'positive definite'),
    ('dp_controller', 'psi_l: [1.0, 1.0, 1.0, 1.0]', 'psi_l', '3*harmonics'),
    ('vessel_sim', 'mass_matrix: [1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]', 'mass_matrix',
     'not symmetric'),
    ('vessel_sim', 'mass_matrix: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]', 'mass_matrix',
     'not positive definite'),
])
def test_bad_scenario_files_name_the_key(tmp_path, paper_config, section, body, key, words):
    # paper.yaml with one key made bad: the deeper checks (built objects) name it too.
    doc = yaml.safe_load(open(paper_config))
    doc[section]['ros__parameters'].update(yaml.safe_load(body))
    path = write(tmp_path, yaml.safe_dump(doc))
    with pytest.raises(ConfigError, match=words) as info:
        s = Scenario.from_file(path)
        s.controller()
    assert info.value.name == key


def test_required_keys_are_refused_by_name_when_missing(tmp_path, paper_config):
    # A vessel file must give its model and gains: nothing silently comes from the paper.
    doc = yaml.safe_load(open(paper_config))
    for section, key in (('vessel_sim', 'damping_matrix'), ('dp_controller', 'psi')):
        bad = yaml.safe_load(yaml.safe_dump(doc))
        del bad[section]['ros__parameters'][key]
        with pytest.raises(ConfigError, match='required') as info:
            Scenario.from_file(write(tmp_path, yaml.safe_dump(bad)))
        assert info.value.name == f'{section}.{key}'


def test_schema_defaults_are_not_the_papers(paper_config):
    # The paper's numbers live in paper.yaml only: no schema default equals its value
    # there, except values that are neutral anyway (zeros, the unit choices, time steps).
    paper = load_params_file(paper_config)
    neutral = {'initial_nu', 'theta0', 'initial_yaw_unit', 'reference.yaw_unit',
               'integration_step', 'step_period', 'control_period', 'control',
               'l2_norm', 'disturbance.bias', 'disturbance.amplitude', 'disturbance.frequency',
               'disturbance.phase', 'discretisation.integration', 'discretisation.tau_uses',
               'use_sim_time'}  # rclpy's own parameter, not the schema's
    for node, values in paper.items():
        schema = {p.name: p for p in SCHEMAS[node]}
        for name, value in values.items():
            if name in neutral:
                continue
            assert schema[name].default != value, f'{node}.{name} defaults to the paper value'


def paper_sections_only(paper_config, tmp_path, **sim):
    """Write paper.yaml's sections of the paper's scenario only (no state_estimator)."""
    data = yaml.safe_load(open(paper_config))
    data = {k: data[k] for k in ('vessel_sim', 'trajectory', 'dp_controller', 'offline_run')}
    data['vessel_sim']['ros__parameters'].update(sim)
    path = tmp_path / 'paper_only.yaml'
    path.write_text(yaml.safe_dump(data))
    return str(path)


def test_a_params_file_needs_only_the_sections_of_the_nodes_it_runs(paper_config, tmp_path):
    from marine_dp.core.simulation import SampledLoop
    sc = Scenario.from_file(paper_sections_only(paper_config, tmp_path))
    assert 'state_estimator' not in sc.sections  # its model is required: left out
    # The allocator's section has no required keys: it takes its defaults.
    assert sc.sections['thrust_allocator']['allocation.solver'] == 'daqp'
    SampledLoop(sc).run(0.1)
    # On sensors without odometry the loop needs the estimator: refused, naming it.
    sensed = paper_sections_only(paper_config, tmp_path, sensors={'enabled': True},
                                 publish_odom=False)
    with pytest.raises(ConfigError, match=r'^state_estimator: no state_estimator section'):
        SampledLoop(Scenario.from_file(sensed))
    # A section the offline run always needs: refused naming it, not a KeyError.
    data = yaml.safe_load(open(paper_config))
    del data['dp_controller']
    (tmp_path / 'no_law.yaml').write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r'^dp_controller: no dp_controller section'):
        Scenario.from_file(str(tmp_path / 'no_law.yaml'))
    # The command says it in one line, exit 2, no traceback.
    out = subprocess.run([sys.executable, '-m', 'marine_dp.cli.reproduce', '--config', sensed,
                          '--control', 'sampled', '--harmonics', '0', '--duration', '1',
                          '--no-du2018', '--output', str(tmp_path / 'r.json')],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines() == [
        'reproduce_paper: state_estimator: no state_estimator section in the params files, '
        'and vessel_sim runs on its sensors without odometry (sensors.enabled true, '
        'publish_odom false): the state estimator closes the loop']


def test_not_a_params_file(tmp_path):
    with pytest.raises(ConfigError, match='ros__parameters'):
        load_params_file(write(tmp_path, 'vessel_sim: {k1: 1}\n'))
    with pytest.raises(ConfigError, match='unknown section'):
        load_scenario(write(tmp_path, 'boat:\n  ros__parameters: {}\n'))
    with pytest.raises(ConfigError, match='cannot be read'):
        load_params_file(str(tmp_path / 'missing.yaml'))
    bad = tmp_path / 'latin1.yaml'
    bad.write_bytes('vessel_sim:\n  ros__parameters: {name: "f\xf6hn"}\n'.encode('latin-1'))
    with pytest.raises(ConfigError, match=r'latin1.yaml: is not UTF-8 text'):
        load_params_file(str(bad))


def test_a_file_read_again_is_its_text_now_and_a_copy(tmp_path):
    # A parsed text is kept (a study reads the same files for every run): a rewrite of the
    # same size in the same instant is still read as it is now, and no caller's change to
    # what it was given reaches the next.
    path = write(tmp_path, 'vessel_sim:\n  ros__parameters: {wind: {speed: 5.0}, ids: [1, 2]}\n')
    first = load_params_file(path)
    first['vessel_sim']['ids'].append(3)
    assert load_params_file(path)['vessel_sim'] == {'wind.speed': 5.0, 'ids': [1, 2]}
    write(tmp_path, 'vessel_sim:\n  ros__parameters: {wind: {speed: 7.0}, ids: [1, 2]}\n')
    assert load_params_file(path)['vessel_sim'] == {'wind.speed': 7.0, 'ids': [1, 2]}


def test_core_imports_without_rclpy():
    # The numerical core must not pull in ROS: block rclpy and import every core module.
    code = textwrap.dedent('''
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] in ('rclpy', 'rosidl_runtime_py', 'nav_msgs'):
                    raise ImportError('blocked ' + name)
        sys.meta_path.insert(0, Block())
        import marine_dp.core.kinematics, marine_dp.core.model, marine_dp.core.reference
        import marine_dp.core.controller, marine_dp.core.simulation, marine_dp.config.schema
        import marine_dp.cli.reproduce
        assert 'rclpy' not in sys.modules
        print('ok')
        ''')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == 'ok'


@pytest.mark.parametrize('path', sorted(
    glob.glob(os.path.join(os.path.dirname(__file__), '..', 'config', '*.yaml'))
    + glob.glob(os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels', '*.yaml'))))
def test_params_file_loader_agrees_with_rclpy(path):
    # The offline loader (and dp_demo's bringup) against rclpy's own parser, per node, on
    # every params file the package installs.
    from rclpy.parameter import parameter_dict_from_yaml_file, parameter_value_to_python
    ours = load_params_file(path)
    assert ours
    for node, values in ours.items():
        theirs = parameter_dict_from_yaml_file(path, target_nodes=[node])
        theirs = {name: parameter_value_to_python(p.value) for name, p in theirs.items()}
        assert values == theirs, node


def test_the_parameter_reference_is_the_schemas():
    # docs/parameters.md is generated from SCHEMAS; regenerate it with the command it names.
    from marine_dp.config.reference import parameter_reference
    path = os.path.join(os.path.dirname(__file__), '..', 'docs', 'parameters.md')
    with open(path) as f:
        assert f.read() == parameter_reference(), (
            'docs/parameters.md is stale: '
            'python -m marine_dp.config.reference > docs/parameters.md')
