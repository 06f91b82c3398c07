"""Overspeed protection, constraints seen inside the step, located times to speed, standstill and shifts."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cvpst_gym  # noqa: F401
from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn
from cvpst_gym.envs.params import observation_table
from cvpst_gym.units import RAD_S_PER_RPM

LIMIT_RPM = 3850.0
"""The default redline (3500 rpm) + 10 %."""
TOLERANCE = 1e-6
"""Relative: the limit is met to the event location's tolerance."""
RANDOMIZE = {"grade_percent": [-20, 20], "payload_kg": [0, 2000], "wind_kmh": [-150, 150]}
IDS = ("cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0")


def _unwrapped_state(env):
    return env.unwrapped._state


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    actions=st.lists(
        st.tuples(st.sampled_from([-1.0, -0.3, 0.0, 0.3, 1.0]), st.floats(-1.0, 1.0)), min_size=1, max_size=40
    ),
    repeat=st.integers(1, 8),
    grade=st.floats(-20.0, 20.0),
    start_kmh=st.floats(0.0, 120.0),
    env_id=st.sampled_from(IDS),
)
def test_no_action_sequence_overspeeds_the_engine(actions, repeat, grade, start_kmh, env_id):
    """Any held ratio/pedal sequence keeps the engine at or below redline + 10 % at every instant."""
    kw = {} if env_id.endswith("Cycle-v0") else {"target_speed_kmh": 200.0}
    env = gym.make(env_id, grade_percent=grade, **kw)
    options = {} if env_id.endswith("Cycle-v0") else {"initial_speed_kmh": start_kmh}
    env.reset(seed=0, options=options)
    for a in actions:
        for _ in range(repeat):
            _, _, term, trunc, info = env.step(np.array(a))
            assert info["engine_speed_max_rpm"] <= LIMIT_RPM * (1 + TOLERANCE), info["engine_speed_max_rpm"]
            assert info["engine_speed_max_rpm"] >= info["engine_speed_rpm"] - 1e-9
            if term or trunc:
                return


@pytest.mark.parametrize("env_id", IDS)
def test_random_steps_never_overspeed_nor_leave_the_observation_ranges(env_id):
    """⅓ × 10⁶ random steps per id at N = 256 with randomised roads: engine ≤ limit, nothing clipped."""
    n, steps = 256, 1302
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", randomize=RANDOMIZE)
    table = {e.name: e for e in observation_table(venv.unwrapped.params)}
    cap = venv.unwrapped.params.powertrain.cvpst.belt_torque_capacity
    venv.reset(seed=7)
    rng = np.random.default_rng(7)
    top = 0.0
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, (n, 2))
        a[:, 0] = np.sign(a[:, 0]) * np.maximum(np.abs(a[:, 0]), 0.5)  # long runs to the stops
        _, _, _, _, info = venv.step(a)
        top = max(top, float(info["engine_speed_max_rpm"].max()))
        speed = info["speed_kmh"] / 3.6
        assert np.all(speed <= table["speed"].high)
        acc = info["acceleration"]
        assert np.all((acc >= table["acceleration"].low) & (acc <= table["acceleration"].high))
        load = info["belt_torque_nm"] / cap
        assert np.all((load >= table["belt_load"].low) & (load <= table["belt_load"].high))
    assert LIMIT_RPM * 0.99 < top <= LIMIT_RPM * (1 + TOLERANCE), top  # reached, never passed


def _at(env, speed, rc, gear=0, locked=1):
    s = _unwrapped_state(env)
    s.S[itg.SPEED, 0] = speed
    s.S[itg.VARIATOR_RATIO, 0] = rc
    s.G[kn.G_GEAR, 0] = gear
    s.G[kn.G_LOCKED, 0] = locked


def _mid_step_peak(n_substeps: int) -> dict:
    env = gym.make("cvpst_gym/Accel-v0", target_speed_kmh=200.0, n_substeps=n_substeps)
    env.reset(seed=0, options={"grade_percent": 20.0})
    pt = env.unwrapped.params.powertrain
    rtf_max = float(pt.transmission_ratio(pt.cvpst.rc_max, 0)) * pt.vehicle.final_drive_ratio
    speed = 3580.0 * RAD_S_PER_RPM * pt.vehicle.wheel_radius / rtf_max
    _at(env, speed, pt.cvpst.rc_max - 0.04)
    return env.step(np.array([1.0, -1.0]))[4]


def test_a_mid_step_redline_crossing_is_a_violation():
    """The ratio runs into rc_max 10 ms into the step (engine up past the redline), then the car slows uphill.

    The engine ends the step below the redline but was above it inside: the overspeed degree is
    judged on the located maximum, so the step counts as violated. The maximum agrees with the
    largest step end of 200 sub-steps.
    """
    info = _mid_step_peak(1)
    assert info["engine_speed_rpm"] < 3500.0 < info["engine_speed_max_rpm"], info
    assert info["constraint_overspeed"] > 0.0
    fine = _mid_step_peak(200)
    assert info["engine_speed_max_rpm"] == pytest.approx(fine["engine_speed_max_rpm"], abs=0.5)


def _time_to_20(dt: float, n_substeps: int = 1) -> tuple[float, float]:
    """Located and linearly interpolated 0–20 km/h times at full throttle, the ratio held at rc_max."""
    env = gym.make("cvpst_gym/Accel-v0", dt=dt, n_substeps=n_substeps, target_speed_kmh=20.0)
    env.reset(seed=0)
    prev = (0.0, 0.0)
    while True:
        _, _, term, trunc, info = env.step(np.array([1.0, 1.0]))
        if term:
            t0, v0 = prev
            t1, v1 = info["time_s"], info["speed_kmh"]
            return info["target_time_s"], t0 + (20.0 - v0) / (v1 - v0) * (t1 - t0)
        assert not trunc
        prev = (info["time_s"], info["speed_kmh"])


def test_time_to_speed_is_the_located_crossing():
    """The 0.1 s step's located crossing agrees with a 0.5 ms reference to < 1 ms (interpolation: not)."""
    located, interpolated = _time_to_20(0.1)
    reference, _ = _time_to_20(0.0005)
    assert abs(located - reference) < 1e-3, (located, reference)
    assert abs(interpolated - reference) > abs(located - reference)


def test_the_ratio_stays_put_at_standstill():
    """A car held by its brakes cannot move its variator, however hard the ratio is commanded."""
    env = gym.make("cvpst_gym/Cycle-v0", cycle="udds")
    env.reset(seed=0)
    rc0 = _unwrapped_state(env).S[itg.VARIATOR_RATIO, 0]
    for a0 in (-1.0, 1.0, -1.0):
        for _ in range(5):
            _, _, _, _, info = env.step(np.array([a0, -1.0]))
            assert info["speed_kmh"] == 0.0 and info["variator_ratio"] == rc0


def test_the_ratio_stops_with_the_car_and_the_gearbox_returns_to_first():
    """Braking to a stop in second: the ratio moves only while the car rolls; then first, held."""
    env = gym.make("cvpst_gym/Cycle-v0", cycle="udds", min_dwell=0.5)
    env.reset(seed=0)
    _at(env, 1.0, 1.2, gear=1)
    _unwrapped_state(env).S[kn.S_SINCE_SHIFT, 0] = 10.0
    _, _, _, _, info = env.step(np.array([-1.0, -1.0]))  # 0.8 g from 1 m/s: stops after ≈ 0.13 s
    if info["speed_kmh"] > 0.0:
        _, _, _, _, info = env.step(np.array([-1.0, -1.0]))
    assert info["speed_kmh"] == 0.0
    assert info["step_up_gear"] == 0  # back to first at rest
    rc_stop = info["variator_ratio"]
    assert 0.5 < rc_stop < 1.2  # it moved while rolling, not for the whole step at 4 /s
    for _ in range(20):  # asked for an upshift at rest (rc pushed down): first is held, rc stays
        _, _, _, _, info = env.step(np.array([-1.0, -1.0]))
        assert info["step_up_gear"] == 0 and info["variator_ratio"] == rc_stop


def test_every_shift_waits_for_the_dwell_and_is_counted_and_paid():
    """Bang-bang ratio commands far below the speed limit: shifts are ≥ min_dwell apart, counted, paid."""
    dwell = 1.0
    env = gym.make("cvpst_gym/Accel-v0", min_dwell=dwell, initial_speed_kmh=25.0, time_limit_s=30.0)
    env.reset(seed=0)
    rng = np.random.default_rng(3)
    times, gears, count, paid = [], [0], 0, 0.0
    a0 = -1.0
    for _ in range(200):
        if rng.random() < 0.2:
            a0 = -a0
        _, _, term, trunc, info = env.step(np.array([a0, -1.0]))
        assert info["engine_speed_max_rpm"] < LIMIT_RPM  # no protective shift in this test
        if info["step_up_shifts"] > count:
            times.append(info["time_s"])
            count = info["step_up_shifts"]
        gears.append(info["step_up_gear"])
        paid += info["reward_shift"]
        if term or trunc:
            break
    assert count >= 4
    assert count == int(np.count_nonzero(np.diff(gears)))
    assert np.all(np.diff(times) >= dwell - 0.1 - 1e-9)  # shift instants inside 0.1 s steps
    weight = env.unwrapped.params.reward.shift
    assert weight > 0 and paid == pytest.approx(-weight * count)
