"""``cvpst calibrate``: refit the thesis's unknown parameters on table 6-4's five-speed column."""

from __future__ import annotations

import argparse
import math

from cvpst_gym import strict_json
from cvpst_gym.calibration import calibrate, residuals
from cvpst_gym.cli import checks
from cvpst_gym.config import load_powertrain

UNREACHED = "null: the run did not reach that speed"
"""Why a time or residual of ``--json`` is ``null`` (strict JSON, :mod:`cvpst_gym.strict_json`)."""


def _with_reasons(section: dict) -> dict:
    """``section`` plus ``<key>_reason`` beside each per-speed mapping that holds an unreached speed."""
    out = dict(section)
    for key, value in section.items():
        if isinstance(value, dict) and any(
            isinstance(v, float) and not math.isfinite(v) for v in value.values()
        ):
            out[f"{key}_reason"] = UNREACHED
    return out


def add_parser(subparsers) -> None:
    """Register ``cvpst calibrate``."""
    p = subparsers.add_parser(
        "calibrate",
        help="fit frontal area, driveline efficiency and rolling form to table 6-4's five-speed row",
        description=(
            "Grid search + refinement of (frontal area, eitaf*eitagear, rolling-resistance form) "
            "against the standard five-speed torque-limited times of table 6-4, run as the thesis's "
            "program does (rigid launch, Gillespie mass factor). Prints the fit and the residuals of "
            "the configured car."
        ),
    )
    p.add_argument(
        "--vehicle",
        default=None,
        help="composed config: a file, or a shipped config by name (default: thesis_vehicle.yml)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the calibration and print it."""
    pt = load_powertrain(None if args.vehicle is None else checks.config_file("--vehicle", args.vehicle))
    fit = calibrate(pt)
    frozen = residuals(pt)
    out = {
        "fit": {
            "frontal_area_m2": fit.frontal_area,
            "driveline_efficiency_product": fit.driveline_efficiency,
            "rolling_model": fit.rolling_model,
            "times_s": fit.times,
            "residuals_s": fit.residuals,
            "rms_s": fit.rms,
        },
        "configured_car_residuals_s": frozen,
    }
    if args.json:
        out = {**_with_reasons(out), "fit": _with_reasons(out["fit"])}
        print(strict_json.dumps(out, {"rms_s": "null: some speed was not reached"}))
        return 0
    print(
        f"fit: frontal area {fit.frontal_area:.3f} m², eitaf·eitagear {fit.driveline_efficiency:.4f}, "
        f"rolling '{fit.rolling_model}', rms residual {fit.rms:.3f} s, worst {fit.worst:.3f} s"
    )
    print("speed km/h   thesis s   fit s   residual s   configured car residual s")
    from cvpst_gym.thesis_data import TABLE_6_4

    for i, (k, t) in enumerate(fit.times.items()):
        ref = TABLE_6_4["manual5_tla"][i]
        print(f"{k:>10}   {ref:8.1f}   {t:5.2f}   {fit.residuals[k]:+10.3f}   {frozen[k]:+10.3f}")
    return 0
