"""The ``cvpst`` sub-commands of the agents: ``cvpst train``, ``cvpst evaluate``.

Each module defines ``add_parser(subparsers)``, registered as an entry point of the group
``cvpst.commands`` in pyproject.toml; :mod:`cvpst_gym.cli` finds them there and never imports this
package by name (the core package stays free of ``agents``). ``add_parser`` imports only what the
arguments need (no torch, no stable-baselines3): the work is imported when the command runs.
"""
