"""The command line's flags: the parser every command builds (one-line errors, with the
nearest flag for a mistyped one), argparse types, the one-line failure, the check of a run
folder, the progress-bar rule, a rough duration and the flags ``eval`` and ``reproduce`` share. Light on purpose
(no NumPy): ``harlac.py`` and ``reproduce.py`` build their parsers from it before any heavy
module loads."""

import argparse
import decimal
import difflib
import json
import os
import re
import sys

from constants import SEA_STATE_SIGMA

ROUND_UP = ("each env plays the same number of episodes, so they round up to a multiple of --num-envs "
            "(--episodes 16 --num-envs 64 plays 64)")  # evaluation.counted_episodes


def nearest(word, options):
    """The option closest to a mistyped ``word`` (difflib's ratio of at least 0.6), or None."""
    close = difflib.get_close_matches(word, options, n=1)
    return close[0] if close else None


class Parser(argparse.ArgumentParser):
    """argparse's parser with errors of one line (``prog: message``, exit status 2) instead of
    the usage and the message; an unknown flag names the nearest flag of the command."""

    def parse_args(self, args=None, namespace=None):
        parsed, unknown = self.parse_known_args(args, namespace)
        if unknown:
            flags = [a for a in self._option_string_actions if a.startswith("--")]
            near = {a: n for a in unknown if a.startswith("-") and (n := nearest(a.split("=")[0], flags))}
            hint = (f"did you mean {next(iter(near.values()))}?" if len(near) == 1 else
                    f"did you mean {', '.join(f'{n} for {a}' for a, n in near.items())}?" if near else
                    f"`{self.prog} --help` lists the flags.")
            self.error(f"unrecognized arguments: {' '.join(unknown)}; {hint}")
        return parsed

    def error(self, message):
        print(f"{self.prog}: {message}", file=sys.stderr)
        raise SystemExit(2)


def count(text):
    """argparse type of a count: a whole number >= 1, also in scientific notation (1e6, 2.5e5)
    (argparse names the flag in its error)."""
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


def int_value(text):
    """A whole number written as one (1000000, 1_000_000, 1,000,000 as the docs print it) or in
    scientific notation (1e6, 2.5e5); a fraction (1.5, 1e-3) is an error. Read exactly
    (``decimal``), not through a float."""
    digits = text.strip()
    if re.fullmatch(r"[+-]?\d{1,3}(,\d{3})+", digits):  # thousands grouped by commas
        digits = digits.replace(",", "")
    try:
        value = decimal.Decimal(digits)
    except decimal.InvalidOperation:
        value = None
    if value is None or not value.is_finite() or value != value.to_integral_value():
        raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
    if value.adjusted() > 18:  # 1e999999999 would be a billion-digit int
        raise argparse.ArgumentTypeError(f"must be below 1e19, got {text!r}")
    return int(value)


def speed(text):
    """argparse type of a speed or an intensity in m/s (sigma, V_max): a number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in m/s, e.g. 7, got {text!r}") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be >= 0 (m/s), got {text!r}")
    return value


def fail(prog, message):
    """End a command on an error that is not a misused flag (a missing, corrupt or ill-formed
    file): one line on stderr naming it, exit status 1."""
    print(f"harlac.py {prog}: {message}", file=sys.stderr)
    raise SystemExit(1)


def run_folders(parent):
    """The run folders (those with a config.json) in ``parent``, by name."""
    if not os.path.isdir(parent):
        return []
    return sorted(d for d in os.listdir(parent) if os.path.isfile(os.path.join(parent, d, "config.json")))


def check_run_folder(prog, path, flag=""):
    """End command ``prog`` in one line where the run folder ``path`` (of ``flag``, or the
    command's RUN_DIR) does not exist, naming the run folders beside it (or under results/)."""
    if os.path.isdir(path):
        return
    parent = os.path.dirname(os.path.normpath(path))
    parent = parent if run_folders(parent) else "results"
    known = run_folders(parent)
    beside = f"; the run folders in {os.path.join(parent, '')}: {', '.join(known)}" if known else ""
    fail(prog, f"{flag + ' ' if flag else ''}{path} does not exist{beside}.")


def show_progress(args):
    """A command's progress bar: unless --no-progress, and only where stderr is a terminal
    (in a log file the bar's redraws would interleave with the printed lines)."""
    return not args.no_progress and sys.stderr.isatty()


def rough_duration(seconds):
    """A start line's estimate: "40 s", "12 min", "3.5 h" (two significant figures at most)."""
    if seconds < 90:
        return f"{max(1, round(seconds)):d} s"
    if seconds < 90 * 60:
        return f"{round(seconds / 60):d} min"
    hours = seconds / 3600
    return f"{hours:.1f} h" if hours < 10 else f"{round(hours):d} h"


def add_eval_flags(parser, default_states="all"):
    """The flags `eval` and `reproduce` share: episodes per sea state and the sea states
    (``default_states``: how --help names their default)."""
    parser.add_argument("--episodes", type=count, default=1024,
                        help=f"eval episodes per sea state (default 1024); {ROUND_UP}")
    parser.add_argument("--sea-states", type=int, nargs="+", default=sorted(SEA_STATE_SIGMA),
                        choices=sorted(SEA_STATE_SIGMA), metavar="S",
                        help=f"sea states to evaluate, of 0 4 5 7 8 10 (default: {default_states})")
