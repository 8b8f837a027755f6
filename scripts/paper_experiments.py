"""The paper's experiments: ``python scripts/paper_experiments.py [options]`` (same as ``fabgen experiments``).

Writes ``results.md`` and ``figures/*.png`` into ``--out`` (default: the build folder; ``--out docs`` regenerates
the repository's page); see :mod:`fabgen.tune.experiments`.
"""

from __future__ import annotations

import argparse
import sys

from fabgen.tune.cli import add_experiments_parser


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="paper_experiments")
    sub = parser.add_subparsers(dest="command")
    add_experiments_parser(sub)
    args = parser.parse_args(["experiments", *(sys.argv[1:] if argv is None else argv)])
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
