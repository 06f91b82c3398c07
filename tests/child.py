"""Helpers for tests that start ``cvpst`` in a child process and signal it."""

from __future__ import annotations

import signal


def default_sigint() -> None:
    """In the child (``preexec_fn``): SIGINT back to Python's default handler.

    A suite started in the background (as ``nohup … &`` does) hands its children SIGINT ignored,
    and Python keeps an ignored SIGINT ignored, so the signal tests would see no interrupt.
    """
    signal.signal(signal.SIGINT, signal.default_int_handler)
