"""Thrust allocation: exact where reachable, the documented best where not, limits kept."""

import math
import os

from hypothesis import given, settings, strategies as st
from marine_dp.core.allocation import Allocator, configuration_matrix, POLYGON_SIDES, Thruster
from marine_dp.core.assembly import allocator_from_params, LAYOUT_KEYS, layout_from_params
from marine_dp.core.errors import ConfigError
import numpy as np
import pytest

RAD30 = math.radians(30.0)


def supply_thrusters(rate=100e3, azimuth_rate=RAD30):
    """Two bow tunnels and two stern azimuths of a 76 m supply vessel (test layout)."""
    return [Thruster('bow1', 'tunnel', (30.0, 0.0), 0.5 * math.pi, 150e3, -150e3, rate, 0.0),
            Thruster('bow2', 'tunnel', (22.0, 0.0), 0.5 * math.pi, 150e3, -150e3, rate, 0.0),
            Thruster('aft_port', 'azimuth', (-33.0, -6.0), 0.0, 450e3, 0.0, 3 * rate,
                     azimuth_rate),
            Thruster('aft_stbd', 'azimuth', (-33.0, 6.0), 0.0, 450e3, 0.0, 3 * rate,
                     azimuth_rate)]


def free_allocator():
    """No rate limits that bind within a step: any tau within the limits is reachable."""
    return Allocator(supply_thrusters(rate=1e9, azimuth_rate=100.0), 0.1)


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(a=unit, b=unit, c=st.floats(0.0, 1.0), d=st.floats(-math.pi, math.pi),
       e=st.floats(0.0, 1.0), f=st.floats(-math.pi, math.pi))
def test_a_reachable_tau_is_met_to_1e_6(a, b, c, d, e, f):
    # tau made by commands inside the limits (the azimuths inside the 16-gon).
    alloc = free_allocator()
    inner = 0.95 * math.cos(math.pi / POLYGON_SIDES)
    u = np.array([150e3 * a, 150e3 * b,
                  450e3 * inner * c * math.cos(d), 450e3 * inner * c * math.sin(d),
                  450e3 * inner * e * math.cos(f), 450e3 * inner * e * math.sin(f)])
    tau = alloc.B @ u
    r = alloc.allocate(tau)
    assert r.ok
    assert np.linalg.norm(r.residual) <= 1e-6 * max(np.linalg.norm(tau), 1.0)


def within_limits(alloc, prev_u, prev_angles, r, tol=1e-9):
    i = 0
    for t, a0, a1 in zip(alloc.thrusters, prev_angles, r.angle):
        w = t.width
        du = np.abs(r.u[i:i + w] - prev_u[i:i + w])
        assert np.all(du <= t.rate * alloc.dt * (1 + tol) + tol), t.name  # rate
        if t.name in alloc.failed:
            assert np.all(r.u[i:i + w] == 0.0), t.name
        elif t.kind == 'azimuth':
            assert math.hypot(*r.u[i:i + 2]) <= t.f_max * (1 + tol), t.name
            # The angle never turns faster than the azimuth rate, thrusting or idle.
            turn = abs((a1 - a0 + math.pi) % (2 * math.pi) - math.pi)
            assert turn <= t.azimuth_rate * alloc.dt * (1 + 1e-6) + 1e-9, t.name
        else:
            assert t.f_min * (1 + tol) <= r.u[i] <= t.f_max * (1 + tol), t.name
        i += w


taus = st.lists(st.tuples(st.floats(-1.5e6, 1.5e6), st.floats(-1.5e6, 1.5e6),
                          st.floats(-5e7, 5e7)), min_size=1, max_size=25)


@settings(max_examples=100, deadline=None)
@given(seq=taus, failed=st.sampled_from([None, 'bow1', 'aft_port']))
def test_limits_are_never_violated_and_a_failed_thruster_is_never_commanded(seq, failed):
    alloc = Allocator(supply_thrusters(), 0.1)
    if failed:
        alloc.allocate([2e5, 1e5, 1e6])  # running before the failure
        alloc.fail(failed)
    for tau in seq:
        prev_u, prev_angles = alloc.u.copy(), list(alloc.angles)
        r = alloc.allocate(np.array(tau))
        assert r.ok and np.all(np.isfinite(r.u))
        # A failed thruster stops at once: its rate limit does not apply to the failure.
        within_limits(alloc, _zero_failed(alloc, prev_u), prev_angles, r)


def test_an_idle_azimuth_turns_at_its_rate_to_push_astern():
    # Both azimuths point ahead and idle; tau is astern, beyond the tunnels: an azimuth
    # turns without thrust (as it does) until its cone holds the wrench, then meets it.
    alloc = Allocator(supply_thrusters(), 0.1)
    tau = np.array([-2e5, 0.0, 0.0])
    turn = RAD30 * 0.1
    steps = 0
    while np.linalg.norm(alloc.allocate(tau).residual) > 1e-6 * np.linalg.norm(tau):
        steps += 1
        assert steps < 200, 'the azimuths never turned astern'
    # It must turn past a quarter turn to push astern at all (the tunnels take the sway of
    # a slant), and half a turn at 30 deg/s is 6 s; the thrust ramps at 300 kN/s meanwhile.
    assert 0.5 * math.pi / turn <= steps <= math.pi / turn + 20
    assert all(abs(a) > 0.5 * math.pi for a in alloc.angles[2:])


def _zero_failed(alloc, u):
    u = u.copy()
    i = 0
    for t in alloc.thrusters:
        if t.name in alloc.failed:
            u[i:i + t.width] = 0.0
        i += t.width
    return u


@settings(max_examples=40, deadline=None)
@given(scale=st.floats(2.0, 20.0), d=st.floats(-math.pi, math.pi), yaw=st.floats(-0.3, 0.3))
def test_an_unreachable_tau_gets_the_documented_best(scale, d, yaw):
    # Beyond the force limits, a yaw moment within them: no point within the limits has a
    # lower cost than ours, checked against scipy's SLSQP on the same programme (an
    # independent solver), and heading first: the yaw residual is a small share.
    # Every thruster at full thrust gives at most 1.2 MN in any direction: 2.4 MN or more
    # is beyond reach.
    tau = np.array([scale * 1.2e6 * math.cos(d), scale * 1.2e6 * math.sin(d), yaw * 2e7])
    ours, ref = free_allocator(), Allocator(supply_thrusters(rate=1e9, azimuth_rate=100.0),
                                            0.1, solver='slsqp')
    r, s = ours.allocate(tau), ref.allocate(tau)
    assert r.ok and np.linalg.norm(r.residual[:2]) > 1e5

    def cost(alloc, res):
        v = res.u / alloc.f_max
        e = res.residual / alloc.tau_scale
        return float(v @ v + e @ (alloc.weights * e))
    if s.ok:
        assert cost(ours, r) <= cost(ref, s) * (1 + 1e-6)
    # Heading first (yaw weighted 1000 times): its share of the residual is small.
    rel = np.abs(r.residual) / ours.tau_scale
    assert rel[2] <= rel[:2].max() / 100.0


def test_a_non_finite_tau_is_refused_and_a_bad_thruster_names_its_key():
    alloc = free_allocator()
    with pytest.raises(ValueError):
        alloc.allocate([float('nan'), 0.0, 0.0])
    with pytest.raises(ConfigError) as info:
        Thruster('bow', 'tunnel', (1.0, 0.0), 0.0, -1.0, 0.0, 1.0, 0.0)
    assert info.value.name == 'thrusters.bow.f_max'
    with pytest.raises(ConfigError) as info:
        alloc.fail('stern')
    assert info.value.name == 'thrusters.failure'


def test_configuration_matrix_is_the_lever_arms():
    B = configuration_matrix(supply_thrusters())
    # A tunnel at x = 30 m pushing to starboard: Y = 1, N = 30.
    np.testing.assert_allclose(B[:, 0], [0.0, 1.0, 30.0], atol=1e-12)
    # The port azimuth at (-33, -6): f_x gives N = 6 f_x, f_y gives N = -33 f_y.
    np.testing.assert_allclose(B[:, 2], [1.0, 0.0, 6.0])
    np.testing.assert_allclose(B[:, 3], [0.0, 1.0, -33.0])


# --- the layout in config and the allocator's protocol ------------------------------------

def supply_params(**changes):
    import os
    from marine_dp.config.files import load_params_file
    from marine_dp.config.schema import validate
    path = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels',
                        'supply_vessel.yaml')
    return validate('thrust_allocator', {**load_params_file(path)['thrust_allocator'],
                                         **changes})


def test_the_supply_vessels_layout_is_supply_py_s():
    # Fossen's supply.py since 2024-03: T = [[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 0, 0],
    # [30, 22, -22, -30, -8, 8]]; its layout of 2022 (mains at -L/2, +L/2) under its name.
    import os
    from marine_dp.config.files import load_params_file
    from marine_dp.config.schema import validate
    B = configuration_matrix(layout_from_params(supply_params()))
    np.testing.assert_allclose(B, [[0, 0, 0, 0, 1, 1], [1, 1, 1, 1, 0, 0],
                                   [30, 22, -22, -30, -8, 8]], atol=1e-12)
    path = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels',
                        'supply_vessel_2022_layout.yaml')
    old = validate('thrust_allocator', {**load_params_file(path)['thrust_allocator']})
    np.testing.assert_allclose(configuration_matrix(layout_from_params(old)),
                               [[0, 0, 1, 1], [1, 1, 0, 0], [30, 22, -38.1, 38.1]], atol=1e-12)


def test_a_layout_list_of_the_wrong_length_is_refused_naming_it():
    with pytest.raises(ConfigError) as info:
        layout_from_params(supply_params(**{'thrusters.x': [1.0, 2.0]}))
    assert info.value.name == 'thrusters.x'


def test_allocation_unavailable_leaves_a_thruster_out_and_an_unknown_one_is_refused():
    p = supply_params(**{'allocation.unavailable': ['bow_1']})
    thrusters = layout_from_params(p)
    alloc = allocator_from_params(thrusters, p)
    assert alloc.failed == {'bow_1'}
    for _ in range(50):  # rate limits: many steps to reach a lateral push
        a = alloc.allocate(np.array([0.0, 3e5, 0.0]))
    assert a.thrust[0] == 0.0 and a.ok
    np.testing.assert_allclose(a.achieved, [0.0, 3e5, 0.0], atol=1e-3 * 3e5)
    with pytest.raises(ConfigError) as info:
        allocator_from_params(thrusters, supply_params(**{'allocation.unavailable': ['x']}))
    assert info.value.name == 'allocation.unavailable'


def test_the_azimuth_corners_are_the_allocators_16_gon():
    # The capability analysis takes the corners, the allocator the edges: the same polygon.
    import math
    from marine_dp.core.allocation import azimuth_vertices
    corners = azimuth_vertices(2.0)
    apothem = 2.0 * math.cos(math.pi / POLYGON_SIDES)
    for j in range(POLYGON_SIDES):
        n = np.array([math.cos(2 * math.pi * j / POLYGON_SIDES),
                      math.sin(2 * math.pi * j / POLYGON_SIDES)])
        side = corners @ n
        assert np.all(side <= apothem + 1e-12)
        assert np.sum(np.isclose(side, apothem, rtol=0, atol=1e-12)) == 2  # an edge's two


def test_the_allocator_runtime_answers_each_stamp_and_holds_the_last_safe_command():
    from marine_dp.core import safety
    from marine_dp.runtime.allocator import AllocatorRuntime
    rt = AllocatorRuntime(supply_params())
    tau = np.array([1e5, 5e4, 1e6])
    for k in range(20):  # the rate limits need a few 0.1 s steps from zero
        events = rt.on_wrench(k, tau)
        first = ['diagnostics'] if k == 0 else []  # the limits, once, for a recording
        assert [e[0] for e in events] == ['command', 'achieved', *first]
        assert events[0][1] == k
    np.testing.assert_allclose(events[1][2], tau, rtol=1e-6)
    assert rt.on_wrench(4, np.zeros(3)) == [] and rt.wrench.dropped == {'stamp_backwards': 1}
    held = events[0][2].u.copy()
    rt.allocator._solve_daqp = lambda tau_s: None  # a solver that fails
    events = rt.on_wrench(26, np.array([2e5, 0.0, 0.0]))
    assert events[0][2].ok is False
    np.testing.assert_array_equal(events[0][2].u, held)
    assert rt.status[0] == safety.ERROR and events[-1][:2] == ('log', safety.ERROR)
    level, _, values = rt.diagnostics()
    assert level == safety.ERROR and ('failed allocations', '1') in values


def test_thruster_dynamics_lag_rate_saturation_and_failure():
    from marine_dp.core.allocation import ThrusterDynamics
    tunnel = Thruster('bow', 'tunnel', (30.0, 0.0), 0.5 * math.pi, 100.0, -50.0, 1e9, 0.0)
    az = Thruster('az', 'azimuth', (-30.0, 0.0), 0.0, 100.0, 0.0, 20.0, math.radians(10.0))
    dyn = ThrusterDynamics([tunnel, az], [2.0, 1.0], failure='bow', failure_time=10.0)
    dyn.set_command([80.0, 500.0], [0.0, 0.5 * math.pi])
    h = 0.01
    for k in range(100):  # 1 s
        dyn.step(k * h, h)
    # The tunnel: a first-order lag of 2 s, exact; the azimuth: rate-limited to 20 N/s and
    # turning at 10 deg/s towards 90 deg.
    assert dyn.thrust[0] == pytest.approx(80.0 * (1.0 - math.exp(-0.5)), rel=1e-9)
    assert dyn.thrust[1] == pytest.approx(20.0, rel=1e-9)
    assert dyn.angle[1] == pytest.approx(math.radians(10.0), rel=1e-9)
    dyn.set_command([-500.0, 500.0], [0.5 * math.pi, 0.5 * math.pi])
    for k in range(100, 1000):  # to 10 s: saturated at the reverse limit, then the failure
        dyn.step(k * h, h)
    f1 = 80.0 * (1.0 - math.exp(-0.5))  # towards the reverse limit, the command clipped
    assert dyn.thrust[0] == pytest.approx(-50.0 + (f1 + 50.0) * math.exp(-9.0 / 2.0),
                                          rel=1e-9)
    assert 99.0 < dyn.thrust[1] <= 100.0  # the command 500 N saturated at f_max
    tau = dyn.step(10.0, h)
    assert dyn.thrust[0] == 0.0  # stuck at zero from the failure on
    f, a = dyn.thrust[1], dyn.angle[1]  # only the azimuth pushes now
    assert tau == pytest.approx((f * math.cos(a), f * math.sin(a), -30.0 * f * math.sin(a)))
    with pytest.raises(ConfigError) as info:
        ThrusterDynamics([tunnel], [1.0], failure='stern')
    assert info.value.name == 'thrusters.failure'


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(['', 'bow', 'main']), st.booleans())
def test_a_batch_of_fixed_thrusters_steps_each_run_as_its_own_thrusters_to_the_bit(
        seed, failure, per_run):
    # The rows form (every thruster of every run at once) against the loop over the
    # thrusters of one run on floats, as SampledLoop steps them: equal, not close.
    from marine_dp.core.allocation import ThrusterDynamics
    layout = [Thruster('bow', 'tunnel', (30.0, 1.5), 0.5 * math.pi, 100.0, -80.0, 60.0, 0.0),
              Thruster('main', 'main', (-30.0, -8.0), 0.0, 400.0, -150.0, 90.0, 0.0),
              Thruster('skew', 'main', (-28.0, 8.0), 0.3, 300.0, -100.0, 1e9, 0.0)]
    rng = np.random.default_rng(seed)
    runs, h = 4, 0.02
    names = [failure if rng.random() < 0.5 else '' for _ in range(runs)]
    times = rng.uniform(0.0, 0.4, runs)
    batch = ThrusterDynamics(layout, [2.0, 0.5, 1.0], failure if not per_run else '', 0.2)
    if per_run:
        batch.fail_per_run(names, times)
    singles = [ThrusterDynamics(layout, [2.0, 0.5, 1.0], names[j] if per_run else failure,
                                times[j] if per_run else 0.2) for j in range(runs)]
    f_max = np.array([t.f_max for t in layout])
    for k in range(40):
        command = rng.uniform(-1.3, 1.3, (runs, len(layout))) * f_max
        batch.set_command(command, np.tile([t.alpha for t in layout], (runs, 1)))
        wrench = batch.step(k * h, h)
        for j, single in enumerate(singles):
            single.set_command(command[j], [t.alpha for t in layout])
            assert tuple(w[j] for w in wrench) == single.step(k * h, h)
            assert [f[j] for f in batch.thrust] == single.thrust


VESSELS = os.path.join(os.path.dirname(__file__), '..', 'config', 'vessels')


@pytest.mark.parametrize('files', [['cybership2.yaml'], ['supply_vessel.yaml'],
                                   ['supply_vessel.yaml', 'supply_vessel_azimuth.yaml']])
def test_each_vessel_layout_is_one_layout_and_holds_every_direction(files):
    # vessel_sim's and thrust_allocator's lists are the same layout (written twice: ROS 2
    # params files have no anchors), and the allocator meets a wrench of a tenth of its
    # reach in each direction of each DOF, once the azimuths have turned.
    from marine_dp.config.files import load_scenario
    paper = os.path.join(VESSELS, '..', 'paper.yaml')  # (a controller's required keys)
    sc = load_scenario([paper] + [os.path.join(VESSELS, f) for f in files])
    sim, alloc = sc['vessel_sim'], sc['thrust_allocator']
    assert layout_from_params(sim) and all(
        sim[f'thrusters.{k}'] == alloc[f'thrusters.{k}'] for k in ('names', *LAYOUT_KEYS))
    thrusters = layout_from_params(alloc)
    B = configuration_matrix(thrusters)
    assert np.linalg.matrix_rank(B) == 3
    reach = np.abs(B) @ np.array([t.f_max for t in thrusters for _ in range(t.width)])
    for dof in range(3):
        for sign in (1.0, -1.0):
            a = allocator_from_params(thrusters, alloc)
            tau = np.zeros(3)
            tau[dof] = sign * 0.1 * reach[dof]
            for _ in range(int(60.0 / a.dt)):  # 60 s: any azimuth turns half round
                r = a.allocate(tau)
            assert np.linalg.norm(r.residual) <= 1e-6 * np.linalg.norm(tau), (files, tau)
