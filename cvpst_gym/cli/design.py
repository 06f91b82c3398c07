"""``cvpst design``: the CVPST design procedure of thesis 4.3 / appendix A from the command line.

Units at the command line are the thesis's: speeds in km/h, engine speed in rpm, the belt torque
share in percent, torques in N·m, the wheel radius in m. Every default is the thesis's design
example (4.3.3); with no option the command runs appendix A's case 0.
"""

from __future__ import annotations

import argparse
import math

from cvpst_gym import strict_json
from cvpst_gym.design import DesignInput, DesignResult, design_cvpst
from cvpst_gym.units import kmh_to_ms, ms_to_kmh, rad_s_to_rpm, rpm_to_rad_s

_NOT_GIVEN = ("unlimited", "unknown", "none")


def _optional_float(text: str) -> float | None:
    """A number, or "unlimited"/"unknown"/"none" (the thesis program's words) for not given."""
    if text.strip().lower() in _NOT_GIVEN:
        return None
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected a number or one of {', '.join(_NOT_GIVEN)}, got {text!r}"
        ) from None


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register ``cvpst design`` and its options on the top-level sub-parsers."""
    d = DesignInput()
    p = subparsers.add_parser(
        "design",
        help="design a CVPST: rg, rcg, step-up ratios and gear sizes (thesis 4.3, appendix A)",
        description=(
            "Design a CVPST as the thesis's program does (section 4.3, appendix A): the planetary "
            "ratio rg, the counter-shaft/control ratio rcg, the crossover, the two step-up ratios "
            "and the gear sizes (table 6-3). Which of --belt-torque, --belt-share, --crossover "
            "are given selects the appendix-A design case 0..7. Defaults: the design example of "
            "thesis 4.3.3."
        ),
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    p.add_argument("--rt-max", type=float, default=d.rt_max, help="largest CVPST ratio")
    p.add_argument(
        "--rt-min",
        type=float,
        default=d.rt_min,
        help="smallest CVPST ratio (used only when no belt limit or crossover is given)",
    )
    p.add_argument("--rc-max", type=float, default=d.rc_max, help="largest variator ratio")
    p.add_argument("--rc-min", type=float, default=d.rc_min, help="smallest variator ratio")
    p.add_argument(
        "--crossover",
        type=_optional_float,
        default=None,
        metavar="C0",
        help="crossover coefficient c0, 0 < c0 < 1, or 'unknown' (eq. 4-20)",
    )
    p.add_argument(
        "--belt-share",
        type=_optional_float,
        default=None,
        metavar="PERCENT",
        help="belt torque percentage Tb%%: belt share of the input torque at rc = rc-max, in "
        "PERCENT (0 < Tb%% < 100; the thesis's example uses 40), or 'unlimited'",
    )
    p.add_argument(
        "--belt-torque",
        type=_optional_float,
        default=None,
        metavar="NM",
        help="belt torque capacity Tbmax, N·m, or 'unlimited'",
    )
    p.add_argument("--engine-torque", type=float, default=d.engine_torque, help="engine max torque, N·m")
    p.add_argument("--rto-max", type=float, default=d.rto_max, help="largest overall ratio")
    p.add_argument(
        "--rto-min",
        type=float,
        default=d.rto_min,
        help="smallest overall ratio (overdrive step-up mode)",
    )
    p.add_argument("--final-drive", type=float, default=d.final_drive, help="final drive ratio")
    p.add_argument("--wheel-radius", type=float, default=d.wheel_radius, help="wheel radius, m")
    p.add_argument(
        "--max-speed",
        type=float,
        default=round(ms_to_kmh(d.max_speed), 9),
        metavar="KMH",
        help="target speed Vmax, km/h (cruise step-up mode)",
    )
    p.add_argument(
        "--engine-max-rpm",
        type=float,
        default=round(rad_s_to_rpm(d.engine_max_speed), 9),
        metavar="RPM",
        help="engine maximum operating speed, rpm",
    )
    p.add_argument(
        "--step-up-efficiency",
        type=float,
        default=d.step_up_efficiency,
        help="step-up gear efficiency, at most 1 (checked only; used by the simulation)",
    )
    p.add_argument(
        "--diametral-pitch",
        type=float,
        nargs=2,
        default=[d.planetary_diametral_pitch, d.step_up_diametral_pitch],
        metavar=("PLANETARY", "STEP_UP"),
        help="diametral pitches, teeth per inch, of the planetary/control gears and the step-up gears",
    )
    p.add_argument("--ring-teeth", type=int, default=d.ring_teeth, help="ring gear teeth")
    p.add_argument("--control-teeth", type=int, default=d.control_teeth, help="control gear teeth")
    p.add_argument(
        "--step-up-pinion-teeth",
        type=int,
        nargs=2,
        default=list(d.step_up_pinion_teeth),
        metavar=("SET1", "SET2"),
        help="teeth of the smaller gear of each step-up set",
    )
    p.add_argument(
        "--step-up-mode",
        choices=("overdrive", "cruise"),
        default=d.step_up_mode,
        help="second step-up ratio from rto-min (overdrive, eq. 4-32, the thesis program) or "
        "so that rc = 1 at max-speed (cruise, eq. 4-31)",
    )
    p.add_argument(
        "--continuity-remedy",
        choices=("raise_rst2", "lower_rt_min"),
        default=d.continuity_remedy,
        help="when the ratio jumps at the step-up shift (eq. 4-30): raise rst2 (the thesis "
        "program) or lower rt-min and redesign rg, rcg (the thesis text's example)",
    )
    p.add_argument("--json", action="store_true", help="print the design as one JSON object")
    p.set_defaults(func=run)
    return p


def design_input_from_args(args: argparse.Namespace) -> DesignInput:
    """Build the :class:`DesignInput` from parsed options, converting km/h, rpm and percent.

    Raises:
        ValueError: on an invalid option value, naming the field.
    """
    belt_share = args.belt_share
    if belt_share is not None:
        if not (math.isfinite(belt_share) and 0.0 < belt_share < 100.0):
            raise ValueError(
                "belt_share (--belt-share, percent) must be strictly between 0 and 100 "
                f"(0 < Tb% < 100), got belt_share={belt_share}"
            )
        belt_share = belt_share / 100.0
    return DesignInput(
        rt_max=args.rt_max,
        rt_min=args.rt_min,
        rc_max=args.rc_max,
        rc_min=args.rc_min,
        crossover=args.crossover,
        belt_share=belt_share,
        belt_torque=args.belt_torque,
        engine_torque=args.engine_torque,
        rto_max=args.rto_max,
        rto_min=args.rto_min,
        final_drive=args.final_drive,
        wheel_radius=args.wheel_radius,
        max_speed=kmh_to_ms(args.max_speed),
        engine_max_speed=rpm_to_rad_s(args.engine_max_rpm),
        step_up_efficiency=args.step_up_efficiency,
        step_up_mode=args.step_up_mode,
        continuity_remedy=args.continuity_remedy,
        ring_teeth=args.ring_teeth,
        control_teeth=args.control_teeth,
        step_up_pinion_teeth=tuple(args.step_up_pinion_teeth),
        planetary_diametral_pitch=args.diametral_pitch[0],
        step_up_diametral_pitch=args.diametral_pitch[1],
    )


def format_design(res: DesignResult) -> str:
    """A readable multi-line report of a design."""
    rows = [
        ("design case (appendix A)", f"{res.case}: {res.case_description}"),
        ("rg  (sun/ring, eq. 4-23)", f"{res.rg:.4f}"),
        ("rcg (counter-shaft/control, eq. 4-24)", f"{res.rcg:.4f}"),
        ("rcm (crossover variator ratio)", f"{res.rcm:.4f}"),
        ("c0  (crossover coefficient)", f"{res.c0:.4f}"),
        ("CVPST ratio rt_max … rt_min", f"{res.rt_max:.4f} … {res.rt_min:.4f}"),
        ("variator ratio rc_max … rc_min", f"{res.rc_max:.4f} … {res.rc_min:.4f}"),
        ("rth (CVPST ratio at rc = 1)", f"{res.rth:.4f}"),
        ("rst1 (eq. 4-29)", f"{res.rst1:.4f}"),
        (f"rst2 ({res.step_up_mode})", f"{res.rst2:.4f}"),
        (
            "  rst2 cruise / overdrive / continuity min",
            f"{res.rst2_cruise:.4f} / {res.rst2_overdrive:.4f} / {res.rst2_continuity_min:.4f}",
        ),
        ("continuous without remedy (eq. 4-30)", "yes" if res.continuity else "no"),
        ("remedy applied", res.remedy or "none"),
        (
            "overall ratio start / at rc=1 / min",
            f"{res.rto_max:.4f} / {res.rto_at_rc1:.4f} / {res.rto_min:.4f}",
        ),
        (
            "belt share of input at rc_max / rc_min",
            f"{res.belt_power_share_rc_max:.1%} / {res.belt_power_share_rc_min:.1%}",
        ),
        (
            "belt torque at rc_max / rc_min, N·m",
            f"{res.belt_torque_rc_max:.2f} / {res.belt_torque_rc_min:.2f}",
        ),
    ]
    width = max(len(k) for k, _ in rows)
    lines = ["CVPST design (thesis 4.3, appendix A)", ""]
    lines += [f"{k:<{width}}  {v}" for k, v in rows]
    lines += ["", "Gear sizes (table 6-3)", ""]
    gears = res.gears.gears()
    gw = max(len(g.name) for g in gears)
    lines.append(f"{'gear':<{gw}}  {'teeth':>5}  {'pitch dia. (in)':>15}  {'pd (1/in)':>9}")
    for g in gears:
        lines.append(f"{g.name:<{gw}}  {g.teeth:>5d}  {g.pitch_diameter_in:>15.2f}  {g.diametral_pitch:>9g}")
    gs = res.gears
    lines.append(
        f"ratios from teeth: rg {gs.rg:.4f}, rcg {gs.rcg:.4f}, rst1 {gs.rst1:.4f}, rst2 {gs.rst2:.4f}"
    )
    if res.messages:
        lines += ["", "Messages"]
        lines += [f"- {m}" for m in res.messages]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run the design and print it (a table, or JSON with ``--json``); return the exit code."""
    res = design_cvpst(design_input_from_args(args))
    if args.json:
        print(strict_json.dumps(res.to_dict()))
    else:
        print(format_design(res))
    return 0
