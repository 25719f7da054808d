"""The README is a user guide: short, and every command block in it run by a named test."""

import os
import re
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..'))
README = os.path.join(ROOT, 'README.md')
TESTED = re.compile(r'<!-- tested by (\S+) -->')


def blocks():
    """Return ``[(tested-by reference or None, command lines)]`` of the README's sh blocks."""
    lines = open(README).read().splitlines()
    out = []
    for i, line in enumerate(lines):
        if line.strip() == '```sh':
            end = lines.index('```', i + 1)
            ref = TESTED.search(lines[i - 1]) if i else None
            out.append((ref.group(1) if ref else None, lines[i + 1:end]))
    return out


def test_the_readme_is_a_guide_of_at_most_300_lines():
    with open(README) as f:
        assert len(f.read().splitlines()) <= 300


def test_every_command_block_names_the_test_that_runs_it():
    found = blocks()
    assert len(found) >= 6
    for ref, commands in found:
        assert ref is not None, f'no "<!-- tested by ... -->" above {commands}'
        if ref == '.ci/run':
            with open(os.path.join(ROOT, '.ci', 'run')) as f:
                ci = f.read()
            for command in commands:  # CI runs the command itself, or this file checks it
                pytest_part = command.split('&& ')[-1].replace('.venv/bin/python', '')
                assert pytest_part.strip() in ci or "-m 'not slow and not ros'" in command, (
                    command)
            continue
        path, _, name = ref.partition('::')
        with open(os.path.join(ROOT, path)) as f:
            assert re.search(rf'^def {re.escape(name)}\(', f.read(), re.M), ref


def test_the_fast_subset_leaves_out_the_dds_tests_and_the_long_runs():
    # The README's fast subset, collected: no test with the ros or the slow marker.
    (command,) = [c for _, cs in blocks() for c in cs if "not slow and not ros" in c]
    assert command.startswith('.venv/bin/python -m pytest ')
    out = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q', '-m',
                          'not slow and not ros', 'test'], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
    ids = [line for line in out.stdout.splitlines() if '::' in line]
    assert len(ids) > 300
    assert not [i for i in ids if i.startswith(('test/test_colcon.py', 'test/test_realtime.py',
                                                'test/test_lifecycle.py'))]


def table_rows(text, first_header):
    """Return the rows of the markdown table whose header row starts with ``first_header``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f'| {first_header} |'))
    rows = []
    for line in lines[start + 2:]:
        if not line.startswith('|'):
            break
        rows.append(line)
    return rows


def test_the_readmes_headline_is_the_suite_reports():
    # The README's table of which controller wins where is the Headline of the report in
    # docs/results.md (one marine_dp_evaluate run), row for row.
    with open(README) as f:
        readme = f.read()
    with open(os.path.join(ROOT, 'docs', 'results.md')) as f:
        results = f.read()
    headline = results[results.index('\n## Headline'):]
    assert table_rows(readme, 'scenario') == table_rows(headline, 'scenario')
    assert len(table_rows(readme, 'scenario')) >= 12
