"""The kit's experiments: each ``experiments/<name>/__main__.py`` answers one question, in its
first docstring line, and runs from the repository root as ``python -m experiments.<name>``;
what it measures is written under ``results/experiments/<data folder>/``."""

import argparse
import os

import openmp  # noqa: F401  (before anything imports torch)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))  # the repository


def data_dir(name, results=os.path.join(ROOT, "results")):
    """The folder of an experiment's data: <results>/experiments/<name>/ (made if missing); the
    repository's results/ unless an experiment reads another reproduction's folder."""
    path = os.path.join(results, "experiments", name)
    os.makedirs(path, exist_ok=True)
    return path


def parser(module, doc):
    """The argument parser of ``python -m <module>``: its ``--help`` prints the experiment's
    question (the first line of ``doc``) and the rest of its docstring."""
    name = module.removesuffix(".__main__")
    first, _, rest = doc.strip().partition("\n")
    return argparse.ArgumentParser(prog=f"python -m {name}", description=first, epilog=rest.strip(),
                                   formatter_class=argparse.RawDescriptionHelpFormatter)


def results_and_figures(module, doc, sides=None):
    """The parsed flags of an experiment that reads the run folders and draws a figure:
    ``--results`` (default results) and ``--figures`` (default figures); with ``sides`` (the
    default side A, the default sides B, the methods one may name) also ``--a`` and ``--b``."""
    cli = parser(module, doc)
    cli.add_argument("--results", default="results", help="folder of the run folders (default results)")
    cli.add_argument("--figures", default="figures", help="folder of the figure (default figures)")
    if sides:
        a, b, methods = sides
        cli.add_argument("--a", default=a, choices=list(methods), metavar="METHOD", help=f"side A (default {a})")
        cli.add_argument("--b", nargs="+", default=list(b), choices=list(methods), metavar="METHOD",
                         help=f"the sides it is compared with, each in turn (default {' '.join(b)})")
    return cli.parse_args()
