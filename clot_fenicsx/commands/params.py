"""``clot-fenicsx params``: show, check and write a parameter set.

::

    clot-fenicsx params [--preset {low,middle,high}] [--from FILE.toml]
                        [--set NAME=VALUE ...] [--out FILE.toml [--overwrite]]

The base set is the preset given (default ``middle``) or the ``preset = "..."`` key of the
``--from`` file; the file's values are applied on top, then the ``--set`` overrides (parsed
to each parameter's type; booleans accept true/false/1/0). The resulting table is printed;
``--out`` writes it as a flat TOML file that ``--from`` reads back; an existing file is
replaced only with ``--overwrite``.

An invalid parameter (or parameter file, e.g. an empty one) prints the
:class:`~clot_fenicsx.parameters.ParameterError` message and returns exit code 2 (no
traceback); so does an ``--out`` that exists (without ``--overwrite``) or cannot be written,
checked before anything is printed.
"""

import argparse
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from clot_fenicsx.commands import add_command, standalone_parser
from clot_fenicsx.commands.common import InputError, prepare_output_file, report_input_error
from clot_fenicsx.parameters import (
    DEFAULT_PRESET,
    PRESET_NAMES,
    ClotParameters,
    ParameterError,
    preset,
)

__all__ = ["add_arguments", "build_parser", "check_output_file", "format_table",
           "load_parameters", "main", "parse_assignment", "parse_assignments", "register",
           "run"]

NAME = "params"
HELP = "show, check and write a model parameter set (units mm, MPa, s)"
EPILOG = """\
order: base preset (--preset, or the file's preset key, else middle) -> --from file
values -> --set overrides. Invalid values, an empty --from file and an existing --out
(without --overwrite) are reported with exit code 2.
examples:
  clot-fenicsx params --preset low
  clot-fenicsx params --set b_S=2.5 cd0_over_beta=0.02 --out plate.toml
  clot-fenicsx params --from plate.toml --set evolving_regularization=false"""

#: Exit code for invalid input (bad parameter, unreadable or malformed file).
EXIT_INVALID = 2
#: Exit code when --out cannot be written.
EXIT_WRITE_FAILED = 1


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a CLI assignment ``"NAME=VALUE"`` into ``("NAME", "VALUE")`` (both stripped)."""
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name:
        raise ParameterError(f"expected NAME=VALUE, got {text!r}", None, text)
    return name, value


def parse_assignments(items: Iterable[str]) -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; a repeated name is an error."""
    out: dict[str, str] = {}
    for item in items:
        name, value = parse_assignment(item)
        if name in out:
            raise ParameterError(
                f"{name} is set twice ({name}={out[name]!r} and {name}={value!r})", name, value)
        out[name] = value
    return out


def _format_value(value: Any, derived: bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}" if derived else repr(value)
    return str(value)


def format_table(params: ClotParameters, *, derived: bool = True) -> str:
    """Aligned text table of ``params``: name, value, unit, symbol, meaning; grouped."""
    rows = params.fields_table(derived=derived)
    values = [_format_value(r.value, r.group == "derived") for r in rows]
    wn = max(len(r.name) for r in rows)
    wv = max(len(v) for v in values)
    wu = max(len(r.unit) for r in rows)
    ws = max(len(r.symbol) for r in rows)
    header = f"{'name':<{wn}}  {'value':>{wv}}  {'unit':<{wu}}  {'symbol':<{ws}}  meaning"
    lines = [header, "-" * len(header)]
    group = None
    for r, v in zip(rows, values):
        if r.group != group:
            lines.append(f"[{r.group}]")
            group = r.group
        lines.append(
            f"{r.name:<{wn}}  {v:>{wv}}  {r.unit:<{wu}}  {r.symbol:<{ws}}  {r.meaning}")
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options of the ``params`` command to ``parser``."""
    parser.add_argument(
        "--preset", choices=PRESET_NAMES, default=None,
        help=f"base parameter set by fibrin content (default: {DEFAULT_PRESET}, or the "
             f"file's 'preset' key)")
    parser.add_argument(
        "--from", dest="from_file", metavar="FILE.toml", default=None,
        help="flat TOML file of NAME = VALUE (optionally preset = \"low\") applied on the base")
    parser.add_argument(
        "--set", dest="set", metavar="NAME=VALUE", action="extend", nargs="+", default=None,
        help="override parameters, e.g. --set n_fib=0.15 swelling=current (repeatable)")
    parser.add_argument(
        "--out", metavar="FILE.toml", default=None,
        help="write the resulting parameter set to this TOML file (refused if it exists, "
             "unless --overwrite)")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace an existing --out file")
    parser.set_defaults(func=run)
    return parser


def register(subparsers) -> argparse.ArgumentParser:
    """Add the ``params`` sub-command to ``subparsers`` (from ``add_subparsers()``)."""
    return add_command(subparsers, NAME, HELP, EPILOG, add_arguments)


def build_parser(prog: str = "clot-fenicsx params") -> argparse.ArgumentParser:
    """A stand-alone parser of the ``params`` options (for tests and ``main``)."""
    return standalone_parser(prog, HELP, EPILOG, add_arguments)


def load_parameters(args: argparse.Namespace) -> ClotParameters:
    """The parameter set described by parsed ``params`` options; raises ParameterError."""
    preset_name = getattr(args, "preset", None)
    from_file = getattr(args, "from_file", None)
    overrides = parse_assignments(getattr(args, "set", None) or ())
    base = preset(preset_name) if preset_name is not None else None
    if from_file is not None:
        try:
            params = ClotParameters.from_toml(from_file, base=base)
        except OSError as exc:
            raise ParameterError(f"cannot read parameter file {from_file!r}: "
                                 f"{exc.strerror or exc}") from exc
    else:
        params = base if base is not None else preset(DEFAULT_PRESET)
    return params.with_overrides(overrides)


def check_output_file(path, *, overwrite: bool, what: str = "--out") -> Path:
    """Before anything is computed or printed: ``path`` can be written as a file, in a folder
    that exists, and is not an existing file unless ``overwrite``. Nothing is created.
    Raises :class:`~clot_fenicsx.commands.common.InputError` naming ``what`` and the path."""
    path = prepare_output_file(path, overwrite=overwrite, what=what)
    folder = path.parent
    if not folder.is_dir():
        raise InputError(f"{what} {path}: the folder {folder} does not exist; create it first "
                         "or choose another path")
    return path


def _describe_origin(args: argparse.Namespace) -> str:
    parts = [f"preset {getattr(args, 'preset', None) or DEFAULT_PRESET!r}"]
    if getattr(args, "from_file", None):
        parts = [f"file {args.from_file!r}"] + (
            [f"preset {args.preset!r}"] if getattr(args, "preset", None) else [])
    n_set = len(getattr(args, "set", None) or ())
    if n_set:
        parts.append(f"{n_set} override{'s' if n_set > 1 else ''}")
    return ", ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Execute ``params``: print the table, optionally write TOML; return the exit code."""
    try:
        params = load_parameters(args)
    except ParameterError as exc:
        print(f"clot-fenicsx params: error: {exc}", file=sys.stderr)
        return EXIT_INVALID
    out = getattr(args, "out", None)
    if out:
        try:
            check_output_file(out, overwrite=getattr(args, "overwrite", False))
        except InputError as err:
            return report_input_error(NAME, err)
    print(f"# clot-fenicsx parameters ({_describe_origin(args)}); units mm, MPa, s")
    print(format_table(params))
    if out:
        try:
            params.to_toml(out)
        except OSError as exc:
            print(f"clot-fenicsx params: error: cannot write {out!r}: {exc.strerror or exc}",
                  file=sys.stderr)
            return EXIT_WRITE_FAILED
        print(f"# written to {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``params`` stand-alone: ``python -m clot_fenicsx.commands.params ...``."""
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
