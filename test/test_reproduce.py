"""reproduce_paper: the cases in parallel processes give the tables of the sequential run."""

from marine_dp.cli import reproduce

from conftest import CONFIG


def test_reproduce_in_two_processes_gives_the_sequential_tables():
    short = {'offline_run': {'duration': 1.0}}
    logged = []
    one = reproduce.reproduce(CONFIG, short, [0, 5], log=logged.append, du2018=True, jobs=1)
    two = reproduce.reproduce(CONFIG, short, [0, 5], log=logged.append, du2018=True, jobs=2)
    assert one == two
    assert len(one) == 4 and one[3]  # Table 1, Table 2, the setup, Du's rows
    assert [line.split(':')[0] for line in logged] == [
        'h = 0', 'h = 5', 'Du et al. (2018), our reconstruction'] * 2
