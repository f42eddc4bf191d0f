"""``clot-fenicsx init [--example NAME] > case.toml``: print a commented example case file
that runs as written (docs/run.md): ``strip`` (the notched strip of the README, default),
``sent`` (the single-edge cracked specimen on two rigid pins), ``plate`` (the plate with a
hole, run to separation)."""

from __future__ import annotations

import sys

__all__ = ["register", "run"]


def register(subparsers) -> None:
    from clot_fenicsx.casefile import EXAMPLES

    p = subparsers.add_parser("init", help="print an example case file (clot-fenicsx init > "
                              "case.toml)", description=__doc__.replace("``", ""))
    p.add_argument("--example", metavar="NAME", choices=EXAMPLES, default="strip",
                   help=f"one of: {', '.join(EXAMPLES)} (default strip)")
    p.set_defaults(func=run)


def run(args) -> int:
    from clot_fenicsx.casefile import example_text

    sys.stdout.write(example_text(args.example))
    return 0
