"""Numbers printed in the thesis (Lu 1998) that the project is checked against.

Only data, no computation. Sources are given per item; DIGEST.md in shared/thesis explains how the
flattened tables were read.
"""

from __future__ import annotations

TABLE_6_4_SPEEDS_KMH = (20, 40, 60, 80, 100, 120)
"""The speeds of table 6-4, km/h."""

TABLE_6_4: dict[str, tuple[float, ...]] = {
    # Table 6-4, acceleration times in seconds; first block at 158.5 N·m maximum torque.
    "manual5_tla": (1.1, 2.2, 3.9, 6.3, 9.7, 14.6),
    "cvpst_tla": (1.3, 2.2, 3.6, 5.9, 7.9, 10.9),
    # Second block, 148 N·m: its first column is probably the standard five-speed (DIGEST §6).
    "manual5_148": (1.2, 2.4, 4.2, 6.8, 10.5, 16.0),
    "cvpst_bfea": (1.5, 2.4, 4.0, 6.4, 8.7, 11.7),
    "automatic5_bfea": (1.5, 3.0, 5.5, 9.9, 17.7, 28.7),
}
"""Table 6-4 rows, times (s) to each of :data:`TABLE_6_4_SPEEDS_KMH`."""

TABLE_6_4_LABELS: dict[str, str] = {
    "manual5_tla": "standard 5-speed, torque-limited (158.5 N·m)",
    "cvpst_tla": "CVPST, torque-limited (158.5 N·m)",
    "manual5_148": "standard 5-speed, 148 N·m (second block, first column)",
    "cvpst_bfea": "CVPST, best fuel economy (148 N·m)",
    "automatic5_bfea": "automatic, best fuel economy (148 N·m, approximate)",
}

APPENDIX_B_CVPST_TLA = {
    # Appendix B.1, CVPST torque-limited run, first 2.0 s every 0.1 s (km/h): stage I ends
    # between 1.5 and 1.6 s, where the printed acceleration jumps from 5.67 to 7.92 m/s².
    "time_s": tuple(round(0.1 * i, 1) for i in range(21)),
    "speed_kmh": (
        0.0,
        1.21,
        2.47,
        3.78,
        5.14,
        6.55,
        8.02,
        9.55,
        11.14,
        12.78,
        14.49,
        16.27,
        18.11,
        20.03,
        22.02,
        24.08,
        25.68,
        28.48,
        31.28,
        33.68,
        35.68,
    ),
    "stage_ii_jump_m_s2": (5.67, 7.92),
    "end": (10.9, 120.08),
}
"""Appendix B.1 excerpt: the CVPST torque-limited run as printed by the thesis's program."""
