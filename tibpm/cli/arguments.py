"""Argument parsing of the calibration commands: a parser that returns instead of exiting,
and the option value types they share."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Sequence


class UsageError(Exception):
    """A usage error of a :class:`Parser` (bad or missing option)."""


class HelpExit(Exception):
    """``--help`` (or another argparse exit) with its exit status as ``args[0]``."""


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors and exits raise instead of leaving the process."""

    def error(self, message):
        raise UsageError(message)

    def exit(self, status=0, message=None):
        if message:
            sys.stderr.write(message)
        raise HelpExit(status)


def parse_args(parser: Parser, argv: Sequence[str]):
    """(args, None), or (None, exit status) after a usage error (2) or --help (0)."""
    try:
        return parser.parse_args(argv), None
    except UsageError as exc:
        parser.print_usage(sys.stderr)
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return None, 2
    except HelpExit as exc:
        return None, int(exc.args[0] or 0) if exc.args else 0


def _checked(s: str, convert, kind: str, valid: str, ok):
    """``convert(s)`` when that succeeds and passes ``ok``; ArgumentTypeError "expected KIND"
    (not convertible) or "expected VALID" (converted, not ok) otherwise."""
    try:
        v = convert(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {kind}, got {s!r}") from None
    if not ok(v):
        raise argparse.ArgumentTypeError(f"expected {valid}, got {s!r}")
    return v


def arms_count(s: str):
    """``--arms``: a positive integer or ``"auto"``."""
    if s == "auto":
        return s
    what = "a positive integer or 'auto'"
    return _checked(s, int, what, what, lambda n: n >= 1)


def positive_float(s: str) -> float:
    """A finite number > 0."""
    return _checked(s, float, "a number", "a finite number > 0",
                    lambda v: math.isfinite(v) and v > 0)


def positive_int(s: str) -> int:
    """An integer >= 1."""
    return _checked(s, int, "a positive integer", "a positive integer", lambda v: v >= 1)
