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
    # Appendix B.1, CVPST torque-limited run, every 0.1 s for the first 2.0 s (km/h). The printed
    # acceleration jumps from 5.67 m/s² (t = 1.4 s, 22.02 km/h) to 7.92 m/s² (t = 1.5 s,
    # 24.08 km/h) as stage II begins; at t = 7.9 s the car is at 100.08 km/h with 2.00 m/s²; it
    # ends at 120.08 km/h at 10.9 s.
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
    "accel_m_s2": (
        3.3,
        3.43,
        3.57,
        3.71,
        3.85,
        4.01,
        4.16,
        4.33,
        4.5,
        4.68,
        4.86,
        5.05,
        5.25,
        5.45,
        5.67,
        7.92,
        7.73,
        7.23,
        6.68,
        6.24,
        5.9,
    ),
    "stage_ii_start": {"time_s": 1.5, "speed_kmh": 24.08, "accel_m_s2": 7.92, "accel_before": 5.67},
    "at_100_kmh": {"time_s": 7.9, "speed_kmh": 100.08, "accel_m_s2": 2.00},
    "end": {"time_s": 10.9, "speed_kmh": 120.08},
}
"""Appendix B.1 excerpt: the CVPST torque-limited run as printed by the thesis's program."""
