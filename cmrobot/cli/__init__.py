"""The ``cmrobot`` command line (:func:`main`); one module per group of sub-commands."""

from cmrobot.cli.main import get_argument_parser, main

__all__ = ["get_argument_parser", "main"]
