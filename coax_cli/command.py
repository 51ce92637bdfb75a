"""Shared entry logic of the console scripts (coax-sitl, coax-autopilot, coax-sim)."""
from __future__ import annotations

import argparse
import sys


class InputError(ValueError):
    """Bad user input, said in one line: ``run_command`` prints it and exits 2 (any ValueError
    does; raise this one where the input, not a program error, is the cause)."""


def run_command(parser: argparse.ArgumentParser, argv: list[str] | None = None) -> int:
    """Parse argv and run the chosen subcommand (``func`` default). Bad input (a ValueError:
    broken airframe, malformed table, bad option value) prints ``prog: error: ...`` and
    returns 2."""
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ValueError as e:
        print(f"{parser.prog}: error: {e}", file=sys.stderr)
        return 2
