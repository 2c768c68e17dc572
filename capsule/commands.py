"""Subcommands of the ``capsule`` package beyond ``derive`` and ``limits``.

Each module that adds subcommands is imported here so that ``capsule.cli`` finds it.
"""
