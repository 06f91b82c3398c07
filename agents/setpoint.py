"""The engine-speed action: the policy sets a target engine speed, a ratio controller reaches it.

The env's first action is the variator's ratio rate; a powertrain's transmission controller
instead tracks a target engine speed and shifts the step-up gearbox itself. :class:`EngineSpeedAction`
maps a policy's first action ``a₀ ∈ [−1, 1]`` affinely to a target engine speed
``ω* ∈ [low_rpm, high_rpm]`` and turns it into the env's rate action with the drive-cycle
tracker's own ratio controller (:func:`agents.cycle_baselines.ratio_toward_k`: the total ratio
``ω* r / V``, reached in one step inside the current step-up gear's span, a run into the stop that
shifts beyond it with a 3 % hysteresis, the variator to its largest ratio while the launch clutch
slips). The second action, the pedal, passes through. The env, its reward and its physics are
unchanged; only what the policy's first output means is: no baseline acts here, the policy alone
chooses the engine speed and the pedal (a from-scratch policy, in another action coordinate).

Defaults: ``low_rpm`` 1.08 × the clutch's lock-up speed, the tracker's ``idle_margin``: a target
at the floor keeps the engine above the overrun fuel cut's threshold (1.02 × idle) on a closed
throttle, also while the 3 % hysteresis holds the variator at its stop before a downshift (with
1.05 the engine fell to 1.05/1.03 = 1.019 × idle there, and a floor target got the cut on 52 % of
UDDS's closed-throttle steps at 10–25 km/h). ``high_rpm`` 0.97 × the redline (the tracker's
margin, which ratio transients otherwise cross).

``lookahead`` (off by default, and in every model shipped before it) removes the map's one-step lag:
the total ratio is the one that gives ``ω*`` at the speed the car will have at the end of the step,
``V + a·dt``, and the step-up gearbox shifts up as soon as ``ω*`` lies beyond the current gear's
span (the 3 % hysteresis stays on the downshift). Without it, a hard launch at full throttle holds
the variator at its largest ratio until the engine is *already* past ``ω*``, and the step that
follows overshoots: a constant ``ω*`` of 3,395 rpm on Accel-v0 reached the rev limiter (3,570 rpm)
on 23 steps, and every upshift at the first gear's stop needs ``ω*/0.97``. With it the same
constant action holds the engine within 6 rpm of ``ω*`` (the in-step peak of a constant-rate step)
with no violation (``tests/test_setpoint.py``).

The acceleration ``a`` is the one the car will have with its engine *at* ``ω*``: the powertrain in
hold mode (:func:`held_acceleration_k`) at the observed speed, ratio, gear and grade, under this
action's pedal, with the env's nominal mass and headwind (the map observes neither). Until 2026-12-21
it was the observation's, and a rolling start overshot: the reset leaves the car coasting at
2,250 rpm, the ratio rises at its full rate while the engine's inertia takes power from the
wheels, the observed acceleration is low (2.0–2.5 m/s² against 4.1–4.5 m/s² once the engine is
held), the end-of-step speed came out ~0.6 km/h low, the ratio high, and the engine ran into the
rev limiter (3,566–3,570 rpm) on three of the ten randomised starts of ``cvpst evaluate`` with
the ``es_accel.zip`` of that day. The held acceleration holds those starts at 3,493–3,496 rpm.

:class:`EngineSpeedWrapper` is the same on one Gymnasium env (rl-zoo3's ``env_wrapper``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

from agents.cycle_baselines import (
    N_T,
    T_FULL_BRAKE,
    T_HYSTERESIS,
    T_HYSTERESIS_UP,
    T_MASS,
    T_RATE_STEP,
    T_SLIP_SPEED,
    T_WIND,
    ratio_toward_k,
)
from agents.residual import ComposedActionWrapper
from cvpst_gym.envs import observation as obs_mod
from cvpst_gym.envs.kernel import pedal_k
from cvpst_gym.envs.params import EnvParams
from cvpst_gym.physics.jit import njit
from cvpst_gym.physics.vehicle import V_RADIUS, V_RF
from cvpst_gym.powertrain import CLUTCH_FROM_SPEEDS, N_OUT, P_N_GEARS, evaluate_k, transmission_ratio_k
from cvpst_gym.units import RAD_S_PER_RPM as RPM

NAME = "engine_speed"
"""The action map's name in configs and model metadata."""

_COLS = ("speed", "variator_ratio", "step_up_gear", "acceleration", "grade")


class EngineSpeedAction:
    """``compose(obs, a)``: env actions for scaled observations and engine-speed actions (module docstring).

    Args:
        params: The env's parameters (``env.unwrapped.params``).
        low_rpm: Target engine speed at ``a₀ = −1``; None: 1.08 × the clutch's lock-up speed.
        high_rpm: Target engine speed at ``a₀ = +1``; None: 0.97 × the redline.
        lookahead: Aim at the speed at the end of the step, and shift up at the span's end
            (module docstring).
    """

    def __init__(
        self,
        params: EnvParams,
        low_rpm: float | None = None,
        high_rpm: float | None = None,
        lookahead: bool = False,
    ) -> None:
        """The map for the env described by ``params``."""
        pt = params.powertrain
        low = 1.08 * pt.clutch_speed if low_rpm is None else float(low_rpm) * RPM
        high = 0.97 * pt.engine.max_speed if high_rpm is None else float(high_rpm) * RPM
        if not (np.isfinite(low) and np.isfinite(high) and 0.0 < low < high):
            raise ValueError(
                f"engine-speed action: low_rpm and high_rpm must be finite with 0 < low_rpm < high_rpm, "
                f"got low_rpm={low / RPM:g}, high_rpm={high / RPM:g} (an end not given is its default: "
                f"1.08 × the clutch's lock-up speed, 0.97 × the redline)"
            )
        self.low, self.high = low, high
        self.lookahead = bool(lookahead)
        self._ahead = params.dt if self.lookahead else 0.0  # setpoint_k's lookahead (s; 0: off)
        entries = params.observation_table()
        names = [e.name for e in entries]
        self._cols = np.array([names.index(n) for n in _COLS], dtype=np.int64)
        sc = obs_mod.scaling(entries)
        self._half, self._centre = (
            np.asarray(sc.half, dtype=np.float64),
            np.asarray(sc.centre, dtype=np.float64),
        )
        self._P = pt.packed
        t = np.zeros(N_T)
        t[T_HYSTERESIS] = 0.03
        t[T_HYSTERESIS_UP] = 0.0 if self.lookahead else 0.03
        t[T_RATE_STEP] = params.rc_rate_max * params.dt
        t[T_SLIP_SPEED] = pt.clutch_speed * (1.0 - 1e-6)
        # The env's nominal car (its mass with the task's payload, its headwind), as the tracker's
        # vector holds it, for the lookahead's held acceleration; the pedal as the env reads it.
        t[T_MASS], t[T_WIND] = pt.vehicle.total_mass + params.payload, params.wind
        t[T_FULL_BRAKE] = params.task.max_brake_decel * t[T_MASS]
        self._T = t
        self._task = float(params.task.kind)

    def kwargs(self) -> dict[str, float | bool]:
        """The map's keywords as a config or the model metadata records them (rpm)."""
        return {"low_rpm": self.low / RPM, "high_rpm": self.high / RPM, "lookahead": self.lookahead}

    def target_speed(self, action: np.ndarray) -> np.ndarray:
        """The target engine speed (rad/s) of policy actions ``(n, 2)``."""
        a0 = np.clip(np.atleast_2d(action)[:, 0].astype(np.float64), -1.0, 1.0)
        return self.low + 0.5 * (a0 + 1.0) * (self.high - self.low)

    def compose(
        self, obs: np.ndarray, action: np.ndarray, episode_start: np.ndarray | None = None
    ) -> np.ndarray:
        """Env actions ``(n, 2)`` float32 for scaled observations ``(n, n_obs)`` and policy actions.

        ``episode_start`` is accepted for the residual's interface; the map keeps no state.
        """
        o = np.ascontiguousarray(np.atleast_2d(obs), dtype=np.float64)
        if not np.all(np.isfinite(action)):
            raise ValueError("engine-speed action: a non-finite observation or action reached the map")
        a = np.ascontiguousarray(np.clip(np.atleast_2d(action), -1.0, 1.0), dtype=np.float64)
        if o.shape[0] != a.shape[0] or a.shape[1] != 2:
            raise ValueError(
                f"engine-speed action: {o.shape[0]} observations need ({o.shape[0]}, 2) actions, "
                f"got {a.shape}"
            )
        out = np.empty((o.shape[0], 2))
        setpoint_k(
            self._P, self._T, self._cols, self._half, self._centre, o, a, self.low, self.high,
            self._ahead, self._task, out,
        )  # fmt: skip
        if not np.all(np.isfinite(out)):
            raise ValueError("engine-speed action: a non-finite observation or action reached the map")
        return out.astype(np.float32)


@njit
def held_acceleration_k(P, speed, rc, gear, w_set, throttle, brake, grade, mass, wind, out) -> float:  # type: ignore[no-untyped-def]
    """The car's acceleration once its engine runs at ``w_set`` (rad/s): the powertrain in hold mode.

    The state is the observation's (speed, variator ratio, step-up gear, grade); ``mass`` (kg) and
    ``wind`` (m/s) are the env's nominal car's (the map observes neither). Where the ratio that
    holds ``w_set`` lies beyond a stop, :func:`cvpst_gym.powertrain.evaluate_k` gives the
    acceleration at the observed ratio held still (its outputs into ``out``).
    """
    return evaluate_k(
        P, speed, rc, gear, 0.0, throttle, w_set, grade, wind, mass, False, CLUTCH_FROM_SPEEDS, brake, out
    )  # fmt: skip


@njit
def setpoint_k(P, T, cols, half, centre, obs, action, low, high, ahead, task, out) -> None:  # type: ignore[no-untyped-def]
    """Every row: the rate toward ``ω* r / V`` (:func:`~agents.cycle_baselines.ratio_toward_k`), the pedal.

    ``ahead`` (s; 0: off) is the lookahead: ``V`` is then the speed at the end of the step,
    ``max(V + a·ahead, 0)`` (0.1 m/s at least, as ``V``), at the acceleration ``a`` the car will have
    with its engine at ``ω*`` (:func:`held_acceleration_k`, under this action's pedal read as the
    env reads it for ``task``: :func:`cvpst_gym.envs.kernel.pedal_k`, with ``T``'s mass, headwind
    and full-pedal brake force); at standstill, or where that is not finite, at the observation's
    acceleration.
    """
    r, rf = P[V_RADIUS], P[V_RF]
    outputs = np.empty(N_OUT)
    for i in range(obs.shape[0]):
        speed = max(obs[i, cols[0]] * half[cols[0]] + centre[cols[0]], 0.0)
        rc = obs[i, cols[1]] * half[cols[1]] + centre[cols[1]]
        gear = int(
            min(max(np.rint(obs[i, cols[2]] * half[cols[2]] + centre[cols[2]]), 0.0), P[P_N_GEARS] - 1.0)
        )
        rtf = transmission_ratio_k(P, gear, rc) * rf
        w_set = low + 0.5 * (action[i, 0] + 1.0) * (high - low)
        if ahead > 0.0:  # the speed at the end of the step
            accel = obs[i, cols[3]] * half[cols[3]] + centre[cols[3]]
            if speed > 0.0:
                grade = obs[i, cols[4]] * half[cols[4]] + centre[cols[4]]
                throttle, brake = pedal_k(task, action[i, 1], T[T_FULL_BRAKE])
                held = held_acceleration_k(
                    P, speed, rc, gear, w_set, throttle, brake, grade, T[T_MASS], T[T_WIND], outputs
                )
                if math.isfinite(held):
                    accel = held
            reach = max(speed + accel * ahead, 0.0)
        else:
            reach = speed
        a0, _, _ = ratio_toward_k(P, T, speed, rc, gear, rtf, w_set * r / max(reach, 0.1))
        out[i, 0] = a0
        out[i, 1] = action[i, 1]


def action_map_spec(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The recorded form ``{name: engine_speed, low_rpm, high_rpm, lookahead}`` of the wrapper's keywords.

    ``ValueError`` naming the keyword for an unknown one, a value that is not a number > 0 (rpm)
    or null (the default), ``low_rpm >= high_rpm``, or a ``lookahead`` that is not a bool or null. A given
    end against the other's default is checked on the car (:class:`EngineSpeedAction`). A record
    without ``lookahead`` (every one before it existed) reads as ``false``.
    """
    if not set(kwargs) <= {"low_rpm", "high_rpm", "lookahead"}:
        raise ValueError(f"takes low_rpm, high_rpm and lookahead, got {sorted(kwargs)}")
    lookahead = kwargs.get("lookahead")
    if lookahead is None:
        lookahead = False
    if not isinstance(lookahead, bool):
        raise ValueError(f"lookahead must be true, false or null (false), got lookahead={lookahead!r}")
    for key, v in kwargs.items():
        if key == "lookahead":
            continue
        if v is not None and (
            isinstance(v, bool) or not isinstance(v, int | float) or not 0 < v < float("inf")
        ):
            raise ValueError(f"{key} must be a number > 0 (rpm) or null (the default), got {key}={v!r}")
    low, high = kwargs.get("low_rpm"), kwargs.get("high_rpm")
    if low is not None and high is not None and not low < high:
        raise ValueError(f"needs low_rpm < high_rpm, got low_rpm={low}, high_rpm={high}")
    return {"name": NAME, "low_rpm": low, "high_rpm": high, "lookahead": lookahead}


def make_action_map(spec: dict[str, Any], params: EnvParams) -> EngineSpeedAction:
    """The action map a resolved config or a model's metadata records (``{name: engine_speed, ...}``)."""
    if not isinstance(spec, dict) or spec.get("name") != NAME:
        raise ValueError(
            f"action_map must be {{name: {NAME}, low_rpm, high_rpm, lookahead}}, got action_map={spec!r}"
        )
    try:
        checked = action_map_spec({k: v for k, v in spec.items() if k != "name"})
    except ValueError as exc:
        raise ValueError(f"action_map {exc}") from None
    return EngineSpeedAction(params, checked["low_rpm"], checked["high_rpm"], checked["lookahead"])


class EngineSpeedWrapper(ComposedActionWrapper):
    """One env whose first action is a target engine speed (module docstring): rl-zoo3's ``env_wrapper``.

    The observation, reward and action space are the env's; the env receives
    :meth:`EngineSpeedAction.compose` of the previous observation (of the reset on the first step).
    """

    def __init__(
        self,
        env: gym.Env,
        low_rpm: float | None = None,
        high_rpm: float | None = None,
        lookahead: bool = False,
    ) -> None:
        """Wrap ``env`` (a cvpst env: its ``unwrapped.params`` build the map)."""
        self.action_map = EngineSpeedAction(env.unwrapped.params, low_rpm, high_rpm, lookahead)  # type: ignore[attr-defined]
        super().__init__(env, self.action_map)


def full_launch(
    high_rpm: float,
    lookahead: bool,
    dump_kmh: float | None = None,
    dump_to: float = -1.0,
    dump_over_kmh: float = 0.0,
) -> dict[str, float]:
    """Accel-v0's nominal episode at full throttle with the constant target ``high_rpm``.

    ``dump_kmh``: from that speed on the target drops, the end-of-run energy dump written as a
    rule: ``a₀`` goes from +1 to ``dump_to`` (−1: the floor) at once, or linearly over the next
    ``dump_over_kmh``. Returns the time to 100 km/h (s), the highest engine speed (rpm) and the
    overspeed violation steps.
    """
    env = EngineSpeedWrapper(gym.make("cvpst_gym/Accel-v0"), high_rpm=high_rpm, lookahead=lookahead)
    try:
        _, info = env.reset(seed=0)
        top, violations, speed = 0.0, 0, 0.0
        while True:
            a0 = 1.0
            if dump_kmh is not None and speed >= dump_kmh:
                past = 1.0 if dump_over_kmh <= 0 else min((speed - dump_kmh) / dump_over_kmh, 1.0)
                a0 = 1.0 - (1.0 - dump_to) * past
            _, _, term, trunc, info = env.step(np.array([a0, 1.0], dtype=np.float32))
            speed = float(info["speed_kmh"])
            top = max(top, float(info["engine_speed_max_rpm"]))
            violations += int(info["constraint_overspeed"] > 0)
            if term or trunc:
                return {"time_s": float(info["target_time_s"]), "top_rpm": top, "violations": violations}
    finally:
        env.close()


def main(argv: list[str] | None = None) -> None:
    """``python -m agents.setpoint``: constant-target launches on Accel-v0 (:func:`full_launch`), a table."""
    import argparse

    ap = argparse.ArgumentParser(description="Constant-target full-throttle launches on Accel-v0.")
    ap.add_argument("--high-rpm", type=float, nargs="+", default=[3395.0, 3490.0], help="targets (rpm)")
    ap.add_argument(
        "--dump-kmh", type=float, nargs="*", default=[], help="also with the dump from these speeds"
    )
    ap.add_argument("--dump-to", type=float, default=-1.0, help="a0 of the dump (default -1: the floor)")
    ap.add_argument("--dump-over", type=float, default=0.0, help="km/h over which a0 ramps to it (default 0)")
    args = ap.parse_args(argv)
    if not -1.0 <= args.dump_to <= 1.0:
        ap.error(f"--dump-to must lie in [-1, 1] (an action), got --dump-to {args.dump_to:g}")
    if not args.dump_over >= 0.0:
        ap.error(f"--dump-over must be >= 0 (km/h), got --dump-over {args.dump_over:g}")
    print(
        f"{'target rpm':>10} {'lookahead':>9} {'dump from':>10} {'to a0':>6} {'over':>8} {'time s':>8} "
        f"{'top rpm':>8} {'violations':>10}"
    )
    for high in args.high_rpm:
        for lookahead in (False, True):
            for dump in [None, *args.dump_kmh]:
                r = full_launch(high, lookahead, dump, args.dump_to, args.dump_over)
                where, to, over = (
                    ("-", "-", "-")
                    if dump is None
                    else (f"{dump:g} km/h", f"{args.dump_to:g}", f"{args.dump_over:g} km/h")
                )
                print(
                    f"{high:10.0f} {str(lookahead).lower():>9} {where:>10} {to:>6} {over:>8} "
                    f"{r['time_s']:8.3f} {r['top_rpm']:8.1f} {r['violations']:10d}"
                )


if __name__ == "__main__":
    main()
