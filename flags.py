"""The command line's flags: argparse types, the one-line failure, the progress-bar rule and the
flags ``eval`` and ``reproduce`` share. Light on purpose (no NumPy): ``harlac.py`` and
``reproduce.py`` build their parsers from it before any heavy module loads."""

import argparse
import json
import sys

from constants import SEA_STATE_SIGMA


def count(text):
    """argparse type of a count: a whole number >= 1 (argparse names the flag in its error)."""
    value = int_value(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def key_value(text):
    """argparse type of a KEY=VALUE pair: (key, value), the value read as JSON where it is one
    (0.06, 3, true) and as a string otherwise (beta)."""
    key, sep, value = text.partition("=")
    if not (sep and key and value):
        raise argparse.ArgumentTypeError(f"must be KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def non_negative(text):
    """argparse type of a seed: a whole number >= 0."""
    value = int_value(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be a non-negative integer, got {value}")
    return value


def fail(prog, message):
    """End a command on an error that is not a misused flag (a missing, corrupt or ill-formed
    file): one line on stderr naming it, exit status 1."""
    print(f"harlac.py {prog}: {message}", file=sys.stderr)
    raise SystemExit(1)


def int_value(text):
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None


def show_progress(args):
    """A command's progress bar: unless --no-progress, and only where stderr is a terminal
    (in a log file the bar's redraws would interleave with the printed lines)."""
    return not args.no_progress and sys.stderr.isatty()


def add_eval_flags(parser):
    """The flags `eval` and `reproduce` share: episodes per sea state and the sea states."""
    parser.add_argument("--episodes", type=count, default=1024, help="eval episodes per sea state (default 1024)")
    parser.add_argument("--sea-states", type=int, nargs="+", default=sorted(SEA_STATE_SIGMA),
                        choices=sorted(SEA_STATE_SIGMA), metavar="S",
                        help="sea states to evaluate, of 0 4 5 7 8 10 (default: all)")
