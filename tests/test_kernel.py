"""The compiled core: batch independence, interpreted/compiled agreement, no masked non-finite values."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cvpst_gym  # noqa: F401
from cvpst_gym import integrate as itg
from cvpst_gym.envs import kernel as kn

ROOT = Path(__file__).resolve().parents[1]

RANDOMIZE = {"grade_percent": [-6, 6], "payload_kg": [0, 400], "wind_kmh": [-30, 30]}
KWARGS = {
    "cvpst_gym/Accel-v0": {"time_limit_s": 4.0, "randomize": {**RANDOMIZE, "initial_speed_kmh": [0, 40]}},
    "cvpst_gym/EcoAccel-v0": {"time_limit_s": 3.0, "randomize": {**RANDOMIZE, "initial_speed_kmh": [0, 40]}},
    "cvpst_gym/Cycle-v0": {
        "cycle": ["udds", "us06"],
        "window_s": 20.0,
        "random_offset": True,
        "randomize": RANDOMIZE,
    },
}


def _actions(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random actions with long runs of one ratio direction, so the stops and both shifts happen."""
    a = rng.uniform(-1.2, 1.2, (n, 2))
    a[:, 0] = np.sign(a[:, 0]) * np.maximum(np.abs(a[:, 0]), 0.6)
    return a


def _scalar_twin(env_id: str, seed: int):
    env = gym.make(env_id, **KWARGS[env_id])
    obs, info = env.reset(seed=seed)
    return env, obs, info


@pytest.mark.parametrize("n", [1, 7, 256, 4096])
@pytest.mark.parametrize("env_id", sorted(KWARGS))
def test_vector_car_is_bit_identical_to_a_scalar_env(env_id, n):
    """Car i of an N-car vector env equals a scalar env seeded seed + i, over 2000 steps with resets."""
    steps = 2000
    venv = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **KWARGS[env_id])
    watched = sorted({0, n - 1, n // 2, (7 * n) // 11})
    vobs, vinfo = venv.reset(seed=100)
    twins = {i: _scalar_twin(env_id, 100 + i) for i in watched}
    for i, (_, obs, info) in twins.items():
        assert np.array_equal(vobs[i], obs)
        assert all(vinfo[key][i] == value for key, value in info.items()), i
    rng = np.random.default_rng(n)
    pending = dict.fromkeys(watched, False)
    resets = 0
    for t in range(steps):
        actions = _actions(rng, n)
        vobs, vrew, vterm, vtrunc, vinfo = venv.step(actions)
        for i in watched:
            env = twins[i][0]
            if pending[i]:  # NEXT_STEP: the vector env resets this car on this step
                obs, info = env.reset()
                rew, term, trunc = 0.0, False, False
                resets += 1
            else:
                obs, rew, term, trunc, info = env.step(actions[i])
            pending[i] = term or trunc
            assert np.array_equal(vobs[i], obs), (t, i)
            assert vrew[i] == rew and vterm[i] == term and vtrunc[i] == trunc, (t, i)
            for key, value in info.items():
                assert vinfo[key][i] == value, (key, t, i)
    assert resets >= len(watched)


def test_vector_batch_does_not_change_a_car():
    """The same car, seeded alike, in batches of 1, 3 and 2048 (the threaded kernel) ends bit-identical."""
    finals = []
    for n in (1, 3, 2048):
        venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=n, vectorization_mode="vector_entry_point")
        venv.reset(seed=5)
        rng = np.random.default_rng(9)
        for _ in range(120):
            a = np.tile(_actions(rng, 1), (n, 1))
            obs, *_ = venv.step(a)
        finals.append(obs[0].copy())
    assert np.array_equal(finals[0], finals[1]) and np.array_equal(finals[0], finals[2])


_TRAJECTORY = r"""
import json, sys
import numpy as np
import gymnasium as gym
import cvpst_gym
from cvpst_gym.simulator import simulate
from cvpst_gym.schedules import schedule_for
from cvpst_gym.powertrain import Powertrain

kwargs = json.loads(sys.argv[1])
out = {}
for env_id, kw in kwargs.items():
    env = gym.make(env_id, **kw)
    obs, info = env.reset(seed=3)
    rng = np.random.default_rng(11)
    rows = []
    for t in range(260):
        a = rng.uniform(-1.2, 1.2, 2)
        a[0] = np.sign(a[0]) * max(abs(a[0]), 0.6)
        obs, r, term, trunc, info = env.step(a)
        rows.append([*obs.tolist(), r, *(float(info[k]) for k in sorted(info))])
        if term or trunc:
            env.reset()
    out[env_id] = rows
for transmission, schedule, launch in (("cvpst", "bfea", "clutch"), ("manual5", "tla", "rigid")):
    pt = Powertrain(transmission="cvpst" if transmission == "cvpst" else "step", launch=launch)
    traj = simulate(pt, schedule_for(transmission, schedule), target_speed=100 / 3.6)
    out[transmission + schedule] = [traj.time.tolist(), traj.speed.tolist(), traj.fuel.tolist()]
print(json.dumps(out))
"""


def _run_trajectories(disable_jit: bool) -> dict:
    env = dict(os.environ, NUMBA_DISABLE_JIT="1" if disable_jit else "0")
    res = subprocess.run(
        [sys.executable, "-c", _TRAJECTORY, json.dumps(KWARGS)],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=600, check=True,
    )  # fmt: skip
    return json.loads(res.stdout)


def test_interpreted_and_compiled_kernels_agree():
    """NUMBA_DISABLE_JIT=1 runs the same source as Python: every env id and two schedules agree to 1e-12."""
    compiled = _run_trajectories(False)
    interpreted = _run_trajectories(True)
    for key, rows in compiled.items():
        a, b = np.array(rows, dtype=float), np.array(interpreted[key], dtype=float)
        assert a.shape == b.shape, key
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12, err_msg=key)


def test_the_trajectories_exercise_every_event():
    """The parity trajectories cross clutch lock-up and opening, both variator stops, both step-up
    shifts, and the rev limiter's cut (the overspeed limit: tests/test_overspeed_and_standstill.py)."""
    env = gym.make("cvpst_gym/Accel-v0", **KWARGS["cvpst_gym/Accel-v0"])
    env.reset(seed=3)
    rng = np.random.default_rng(11)
    seen = {"lock": False, "open": False, "up": False, "down": False, "rc_min": False, "rc_max": False}
    seen["cut"] = False
    prev = None
    for _ in range(260):
        a = rng.uniform(-1.2, 1.2, 2)
        a[0] = np.sign(a[0]) * max(abs(a[0]), 0.6)
        _, _, term, trunc, info = env.step(a)
        if prev is not None:
            seen["lock"] |= prev["clutch_slipping"] and not info["clutch_slipping"]
            seen["open"] |= info["clutch_slipping"] and not prev["clutch_slipping"]
            seen["up"] |= info["step_up_gear"] > prev["step_up_gear"]
            seen["down"] |= info["step_up_gear"] < prev["step_up_gear"]
        seen["rc_min"] |= info["variator_ratio"] == 0.5
        seen["rc_max"] |= info["variator_ratio"] == 2.5
        seen["cut"] |= info["engine_speed_max_rpm"] >= 3570.0 * (1 - 1e-6)
        prev = None if (term or trunc) else info
        if term or trunc:
            env.reset()
    assert all(seen.values()), seen


def test_a_non_finite_state_raises_naming_the_quantity_and_the_car():
    """What nan_to_num used to hide is an error: a NaN speed of car 3 stops the step and names both."""
    venv = gym.make_vec("cvpst_gym/Accel-v0", num_envs=5, vectorization_mode="vector_entry_point")
    venv.reset(seed=0)
    venv.unwrapped._state.S[itg.SPEED, 3] = np.nan
    with pytest.raises(ValueError, match=r"non-finite speed for car 3"):
        venv.step(np.zeros((5, 2)))


def test_state_layout_covers_the_rows():
    """The state rows of the kernel are distinct and inside N_S (a layout typo would alias two)."""
    rows = [getattr(kn, k) for k in dir(kn) if k.startswith("S_")]
    assert len(set(rows)) == len(rows) and max(rows) == kn.N_S - 1
    assert min(rows) == itg.N_STATE


def test_parameter_blocks_do_not_overlap():
    """Each component's block of the one parameter vector stays in its own space."""
    from cvpst_gym import powertrain
    from cvpst_gym.physics import cvpst, engine, gearbox, layout, vehicle

    def span(module, prefix):
        idx = [
            v for k, v in vars(module).items() if k.startswith(prefix) and isinstance(v, int) and k.isupper()
        ]
        return min(idx), max(idx)

    blocks = {
        "vehicle": span(vehicle, "V_"), "engine": span(engine, "E_"), "cvpst": span(cvpst, "C_"),
        "gearbox": span(gearbox, "G_"), "car": span(powertrain, "P_"),
    }  # fmt: skip
    layout.check_blocks(blocks)
    with pytest.raises(ValueError, match="overlaps"):
        layout.check_blocks({**blocks, "gearbox": (blocks["cvpst"][1], blocks["gearbox"][1])})


def test_trace_index_is_searchsorted_for_any_hint():
    """The trace lookup started at a hint finds NumPy's ``searchsorted`` index whatever the hint.

    The env step looks its target up, then its preview from there: a hint that is past the answer,
    before it, far before it (beyond the scan) or out of range must all give the same index.
    """
    rng = np.random.default_rng(3)
    env = gym.make("cvpst_gym/Cycle-v0", cycle=["udds", "us06"]).unwrapped
    times = env.params.kernel.times
    assert np.all(np.diff(times) > 0), "the stacked table must be sorted for one search to serve all rows"
    probes = np.concatenate([rng.uniform(times[0] - 5.0, times[-1] + 5.0, 300), times[::97]])
    for tt in probes:
        want = int(np.searchsorted(times, tt, side="right"))
        hints = (0, want, want - 1, want - 5, want - 40, want + 1, want + 50, times.size, -3, times.size + 9)
        for hint in hints:
            assert kn.trace_index_k(times, float(tt), int(hint)) == want, (tt, hint)


_POOL = r"""
import ctypes, json, os
import numba
from cvpst_gym.physics import jit  # noqa: F401  (starts Numba's pool)
numba.get_num_threads()  # starts it if the import did not (a policy of the user's own)
layer = numba.threading_layer()
if layer == "omp":
    ctypes.CDLL("libgomp.so.1").omp_display_env(1)  # the ICVs of the libgomp Numba loaded, to stderr
print(json.dumps({"layer": layer, "env": os.environ.get("OMP_WAIT_POLICY")}))
"""


def _pool(**env: str) -> dict:
    """The child's threading layer, its OMP_WAIT_POLICY after the import, and libgomp's spin count."""
    clean = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"} | env
    res = subprocess.run([sys.executable, "-c", _POOL], capture_output=True, text=True, env=clean, cwd=ROOT,
                         timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    spins = [line.split("'")[1] for line in res.stderr.splitlines() if "GOMP_SPINCOUNT" in line]
    out["spin"] = spins[0] if spins else None
    return out


def test_thread_pool_threads_sleep_when_idle_unless_the_user_says_otherwise():
    """Numba's OpenMP pool starts PASSIVE (no spinning: GOMP_SPINCOUNT 0), the variable is not left
    set for the rest of the process, and a user's own OMP_WAIT_POLICY wins."""
    default = _pool()
    if default["layer"] != "omp":
        pytest.skip(f"Numba's threading layer is {default['layer']}, not OpenMP")
    assert default == {"layer": "omp", "spin": "0", "env": None}
    active = _pool(OMP_WAIT_POLICY="ACTIVE")
    assert active["env"] == "ACTIVE" and int(active["spin"]) > 1_000_000


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"), reason="a compiled view")
def test_an_unmanaged_view_is_the_array_without_its_reference_count():
    """``jit.unmanaged``: the same data, shape and strides (a strided view too), and a null meminfo."""
    import numba
    from numba.core import types
    from numba.extending import intrinsic

    from cvpst_gym.physics.jit import unmanaged

    @intrinsic
    def meminfo_address(typingctx, arr):
        def codegen(context, builder, sig, args):
            ary = context.make_array(sig.args[0])(context, builder, value=args[0])
            return builder.ptrtoint(ary.meminfo, context.get_value_type(types.intp))

        return types.intp(arr), codegen

    @numba.njit
    def fill_through_view(a):
        v = unmanaged(a)
        for i in range(v.shape[0]):
            for j in range(v.shape[1]):
                v[i, j] = 10.0 * i + j
        return v.shape, v.strides, meminfo_address(a), meminfo_address(v), meminfo_address(v[1:, :])

    base = np.zeros((7, 5))
    view = base[::2, 1:]  # not contiguous
    shape, strides, managed, unmanaged_mi, sliced_mi = fill_through_view(view)
    assert shape == view.shape and strides == view.strides
    assert np.array_equal(view, 10.0 * np.arange(4)[:, None] + np.arange(4)[None, :])
    assert np.all(base[1::2] == 0.0) and np.all(base[:, 0] == 0.0)  # nothing written outside the view
    assert managed != 0 and unmanaged_mi == 0 and sliced_mi == 0
