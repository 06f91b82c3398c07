"""The env is the simulator's physics: step-size parity, energy balance and constraint behaviour."""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401
from cvpst_gym.envs.baselines import EngineSpeedTracker
from cvpst_gym.simulator import Trajectory


def _run(actions=None, policy=None, **kw):
    """Roll an Accel episode; return (0–100 km/h time, actions used, last info, all infos)."""
    env = gym.make("cvpst_gym/Accel-v0", time_limit_s=30.0, **kw).unwrapped
    obs, info = env.reset(seed=0)
    infos, used = [info], []
    for k in range(300):
        a = policy.predict(obs)[0] if actions is None else actions[min(k, len(actions) - 1)]
        used.append(a)
        obs, r, term, trunc, info = env.step(a)
        infos.append(info)
        if term or trunc:
            break
    traj = SimpleNamespace(
        time=np.array([i["time_s"] for i in infos]),
        speed=np.array([i["speed_kmh"] / 3.6 for i in infos]),
        acceleration=np.array([i["acceleration"] for i in infos]),
    )
    return Trajectory.time_to_speed(traj, 100 / 3.6), used, info, infos


@pytest.mark.parametrize("rpm, throttle", [(3450.0, 1.0), (2600.0, 0.8)])
def test_0_100_time_within_half_percent_of_fine_step(rpm, throttle):
    """Same action sequence, default 0.1 s step (1 RK4 sub-step) vs 200 sub-steps (0.5 ms)."""
    params = gym.make("cvpst_gym/Accel-v0").unwrapped.params
    t_env, actions, _, _ = _run(policy=EngineSpeedTracker(params, rpm, throttle))
    t_fine, *_ = _run(actions=actions, n_substeps=200)
    assert t_env is not None and t_fine is not None
    assert abs(t_env - t_fine) / t_fine < 0.005


def _energy_errors(infos):
    last = infos[-1]
    gained = last["kinetic_energy_j"] - last["kinetic_energy0_j"]
    spent = last["engine_work_j"] - last["road_work_j"] - last["transmission_loss_j"] - last["clutch_loss_j"]
    spent -= last["shift_loss_j"] + last["accessory_work_j"]
    assert last["energy_residual_j"] == pytest.approx(spent - gained, abs=1e-6 * last["engine_work_j"])
    return gained, spent


def test_energy_balance_over_an_episode_with_throttle_and_ratio_actions():
    """Engine work = ΔKE + road load + transmission, clutch, shift losses + accessories, within 0.1 %."""
    rng = np.random.default_rng(3)
    n = 250
    actions = np.stack([np.clip(rng.normal(-0.05, 0.4, n), -1, 1), rng.uniform(0.0, 1.0, n)], axis=1)
    _, _, last, infos = _run(actions=actions, grade_percent=3.0, payload_kg=150.0)
    gained, spent = _energy_errors(infos)
    assert last["road_work_j"] > 0.1 * last["engine_work_j"]  # the road load is a real share
    assert last["transmission_loss_j"] > 0 and last["clutch_loss_j"] > 0
    assert abs(gained - spent) <= 1e-3 * last["engine_work_j"]


def test_energy_balance_full_throttle_tracking():
    params = gym.make("cvpst_gym/Accel-v0").unwrapped.params
    *_, last, infos = _run(policy=EngineSpeedTracker(params))
    gained, spent = _energy_errors(infos)
    assert abs(gained - spent) <= 1e-3 * last["engine_work_j"]


LEDGER_KEYS = (
    "road_work_j", "transmission_loss_j", "clutch_loss_j", "shift_loss_j", "accessory_work_j", "brake_work_j",
)  # fmt: skip


@pytest.mark.parametrize("env_id", ["cvpst_gym/Accel-v0", "cvpst_gym/EcoAccel-v0", "cvpst_gym/Cycle-v0"])
def test_ledger_closes_per_episode_under_random_actions(env_id):
    """|residual| ≤ 0.1 % of engine work in every episode, and no ledger row ever decreases."""
    env = gym.make(env_id)
    env.action_space.seed(7)
    for episode in range(3):
        _, info = env.reset(seed=episode)
        prev = {k: info[k] for k in LEDGER_KEYS}
        for _ in range(600):
            _, _, term, trunc, info = env.step(env.action_space.sample())
            for k in LEDGER_KEYS:
                assert info[k] >= prev[k] - 1e-9 * max(1.0, abs(prev[k])), (k, info[k], prev[k])
                prev[k] = info[k]
            if term or trunc:
                break
        assert abs(info["energy_residual_j"]) <= 1e-3 * max(info["engine_work_j"], 1e3), info


def test_belt_slip_terminates_after_sustained_overload():
    env = gym.make("cvpst_gym/Accel-v0", powertrain={"cvpst": {"belt_torque_capacity": 90.0}}).unwrapped
    obs, info = env.reset(seed=0)
    pol = EngineSpeedTracker(env.params)
    slip_steps = 0
    for _ in range(300):
        obs, r, term, trunc, info = env.step(pol.predict(obs)[0])
        slip_steps = slip_steps + 1 if info["belt_slip"] else 0
        if term or trunc:
            break
    assert term and not trunc and info["speed_kmh"] < 100.0
    assert slip_steps == 5  # 0.5 s at 0.1 s steps
    assert info["constraint_belt"] == 1.0 and info["reward_slip"] == -1.0


def test_overspeed_degree_and_fuel_cut():
    """Holding the largest ratio at full throttle drives the engine into the rev limiter: it cuts the
    fuel at 3570 rpm (redline + 2 %) and gives it back at the redline, located inside the steps."""
    env = gym.make("cvpst_gym/Accel-v0").unwrapped
    env.reset(seed=0)
    seen = []
    for _ in range(60):
        *_, info = env.step(np.array([1.0, 1.0]))
        seen.append((info["engine_speed_rpm"], info["engine_speed_max_rpm"], info["constraint_overspeed"],
                     info["fuel_rate_gs"]))  # fmt: skip
    rpm, top, deg, fuel = map(np.array, zip(*seen, strict=True))
    cut = 3500.0 * 1.02
    assert top.max() == pytest.approx(cut, rel=1e-6)  # reached, never passed: the cut is located
    assert np.all(top <= cut * (1 + 1e-6))
    assert np.any(fuel == 0.0) and np.any(fuel[rpm > 3500.0] > 0.0)  # cut, and resumed in the band
    assert np.all(deg[top > 3500.0 + 1e-6] > 0) and np.all(deg[top <= 3500.0] == 0.0)
    assert info["constraint_stop"] == 1.0  # and the ratio command is wasted against rc_max


def test_step_up_shift_keeps_total_ratio():
    env = gym.make("cvpst_gym/Accel-v0").unwrapped
    obs, info = env.reset(seed=0)
    pol = EngineSpeedTracker(env.params)
    prev = info
    for _ in range(300):
        obs, r, term, trunc, info = env.step(pol.predict(obs)[0])
        if info["step_up_gear"] != prev["step_up_gear"]:
            break
        prev = info
    assert info["step_up_gear"] == 1 and prev["step_up_gear"] == 0
    assert info["variator_ratio"] > 1.0  # reset upward by the shift (eq. 5-13)
    assert abs(info["engine_speed_rpm"] - 3450.0) < 60.0  # engine speed carried through


def test_rev_limiter_is_located_one_substep_matches_ten():
    """Issue 9, item 5: runs into the rev limiter agree between 1 and 10 RK4 sub-steps per 0.1 s step
    (before it was located, one step across the cut gave 27.27 km/h against 27.94 km/h)."""
    rng = np.random.default_rng(5)
    actions = np.column_stack([np.clip(rng.normal(0.6, 0.5, 80), -1, 1), np.ones(80)])
    runs = {}
    for sub in (1, 10):
        env = gym.make("cvpst_gym/Accel-v0", n_substeps=sub).unwrapped
        env.reset(seed=0)
        rows = []
        for a in actions:
            *_, info = env.step(a)
            rows.append(
                (info["speed_kmh"], info["engine_speed_rpm"], info["fuel_g"], info["engine_speed_max_rpm"])
            )
        runs[sub] = np.array(rows)
    assert runs[1][:, 3].max() >= 3500 * 1.02 * (1 - 1e-6)  # the runs do reach the cut
    np.testing.assert_allclose(runs[1][:, 0], runs[10][:, 0], rtol=1e-5, atol=1e-4)
    # fuel to 5e-4: the traction-control onset at launch is a kink not located (docs/physics.md)
    np.testing.assert_allclose(runs[1][:, 2], runs[10][:, 2], rtol=5e-4)
