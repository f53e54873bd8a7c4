"""The ``ringdot`` command line.

Each ``cmd_*.py`` module in this package contributes commands through ``register(reg)``;
:mod:`.main` discovers them, so adding a command never means editing a shared file.
"""
