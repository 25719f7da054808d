"""
The tree's layers: imports only point down (core <- runtime, recording <- ros <- cli).

config/ (the parameter schema) is under them all and imports only core/errors.py, the
package's leaf; the benchmarks sit over every layer: nothing imports them.  Inside core, the
models take typed values; only the assemblies read a parameter's name.
"""

import ast
import pathlib

import pytest

PKG = pathlib.Path(__file__).resolve().parent.parent / 'marine_dp'

#: What each layer may not import (any import, at module level or inside a function).
_BENCH = 'marine_dp.benchmarks'
_ABOVE_CONFIG = ('marine_dp.core', 'marine_dp.runtime', 'marine_dp.recording', 'marine_dp.ros',
                 'marine_dp.cli', _BENCH)
FORBIDDEN = {
    'config': ('rclpy',) + _ABOVE_CONFIG,
    'core': ('rclpy', 'marine_dp.recording', 'marine_dp.ros', 'marine_dp.cli', _BENCH),
    'runtime': ('rclpy', 'marine_dp.recording', 'marine_dp.ros', 'marine_dp.cli', _BENCH),
    'recording': ('rclpy', 'marine_dp.runtime', 'marine_dp.ros', 'marine_dp.cli', _BENCH),
    'ros': ('marine_dp.cli', _BENCH),
    'cli': (_BENCH,),
    'benchmarks': (),
}
ROS_MESSAGES = ('_msgs', '_interfaces')  # message packages are ROS too


def imported(path):
    """Return every module name a file imports."""
    names = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


CASES = [(layer, f) for layer in FORBIDDEN for f in sorted((PKG / layer).glob('*.py'))]


#: What a layer may import although FORBIDDEN names its package: the package's one leaf.
ALLOWED = {'config': ('marine_dp.core.errors',)}


@pytest.mark.parametrize('layer, path', CASES, ids=[f'{layer}/{p.name}' for layer, p in CASES])
def test_imports_point_down(layer, path):
    for name in imported(path):
        if name in ALLOWED.get(layer, ()):
            continue
        for bad in FORBIDDEN[layer]:
            assert not (name == bad or name.startswith(bad + '.')), f'{path.name} imports {name}'
        if layer in ('config', 'core', 'runtime', 'recording'):
            top = name.split('.')[0]
            assert not top.endswith(ROS_MESSAGES), f'{path.name} imports {name}'


def test_every_module_is_in_a_layer():
    loose = [p.name for p in PKG.glob('*.py') if p.name != '__init__.py']
    assert loose == []
    assert {p.name for p in PKG.iterdir() if p.is_dir() and not p.name.startswith('__')} == {
        'config', 'core', 'runtime', 'recording', 'ros', 'cli', 'benchmarks'}


def core_import_graph():
    """Return ``{module: {core modules it imports}}`` of core/ (function-level imports too)."""
    graph = {}
    for path in sorted((PKG / 'core').glob('*.py')):
        name = f'marine_dp.core.{path.stem}'
        graph[name] = {m for m in imported(path)
                       if m.startswith('marine_dp.core.') and m != name}
    return graph


def test_core_has_no_import_cycle():
    # A law module never imports another's builder: core/registry.py imports them all.
    graph, done, path = core_import_graph(), set(), []

    def visit(node):
        assert node not in path, ' -> '.join(path[path.index(node):] + [node])
        if node in done:
            return
        path.append(node)
        for other in sorted(graph.get(node, ())):
            visit(other)
        path.pop()
        done.add(node)
    for node in graph:
        visit(node)


def test_the_registry_builds_every_controller_type_the_schema_offers():
    from marine_dp.config.schema import SCHEMAS
    from marine_dp.core.registry import CONTROLLER_TYPES
    (param,) = [p for p in SCHEMAS['dp_controller'] if p.name == 'controller.type']
    assert CONTROLLER_TYPES == tuple(param.choices)


#: The modules of core that build models of a node's parameters, or runs of them: the rest
#: of core takes typed values.
ASSEMBLIES = ('assembly', 'registry', 'simulation', 'batch', 'evaluation', 'tuning')


def parameter_reads(path, names):
    """Return ``[(line, key)]`` where ``path`` subscripts by a parameter's name."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(node, ast.Subscript):
            continue
        key = node.slice
        if isinstance(key, ast.Constant) and key.value in names:
            out.append((node.lineno, key.value))
        elif isinstance(key, ast.JoinedStr) and isinstance(key.values[0], ast.Constant):
            head = key.values[0].value  # f'thrusters.{key}': a section's name
            if '.' in head and any(n.startswith(head) for n in names):
                out.append((node.lineno, head + '...'))
    return out


MODELS = sorted(p for p in (PKG / 'core').glob('*.py') if p.stem not in ASSEMBLIES)


@pytest.mark.parametrize('path', MODELS, ids=[p.name for p in MODELS])
def test_core_models_take_typed_values_never_a_parameter_name(path):
    from marine_dp.config.schema import SCHEMAS
    names = {q.name for schema in SCHEMAS.values() for q in schema}
    assert parameter_reads(path, names) == []


def test_the_assemblies_are_where_parameter_names_are_read():
    from marine_dp.config.schema import SCHEMAS
    names = {q.name for schema in SCHEMAS.values() for q in schema}
    reads = {name: parameter_reads(PKG / 'core' / f'{name}.py', names) for name in ASSEMBLIES}
    assert all(reads.values()), [name for name, r in reads.items() if not r]
