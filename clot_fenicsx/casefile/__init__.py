"""Case files: ``clot-fenicsx run CASE.toml`` (docs/run.md, "Case files").

:func:`load` reads a TOML case file, applies ``--set KEY=VALUE`` overrides, validates it
(:mod:`.schema`) and returns the checked dictionary; :func:`~.build.build_case` makes the
:class:`~clot_fenicsx.cases.Case` that :class:`~clot_fenicsx.driver.CaseRun` runs. The
commented examples of ``clot-fenicsx init`` are in ``examples/``.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .build import build_case, case_hash, check_groups, check_mesh, known_groups
from .schema import CaseFileError, validate

__all__ = ["EXAMPLES", "CaseFileError", "apply_overrides", "build_case", "case_hash",
           "check_groups", "check_mesh", "example_text", "known_groups", "load", "loads"]

#: names of the examples of ``clot-fenicsx init --example NAME``
EXAMPLES = ("strip", "sent", "plate")


def example_text(name: str) -> str:
    """The commented example case file ``name`` (one of :data:`EXAMPLES`)."""
    if name not in EXAMPLES:
        raise CaseFileError(f"unknown example {name!r}; known: {', '.join(EXAMPLES)}")
    return resources.files(__package__).joinpath("examples", f"{name}.toml").read_text()


def _parse_value(text: str):
    """A --set value as TOML (number, bool, list, quoted string), else the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_overrides(doc: dict, assignments) -> dict:
    """``doc`` with ``KEY=VALUE`` assignments applied: dotted keys into sections and tables
    (``time.t_end=2``, ``model.parameters.tau_d=0.05``), ``bc.N.key`` for the N-th [[bc]]
    (from 1)."""
    for item in assignments or ():
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise CaseFileError(f"--set {item!r}: expected KEY=VALUE, e.g. time.t_end=2")
        parts = key.split(".")
        node = doc
        for i, part in enumerate(parts[:-1]):
            if isinstance(node, list):
                if not part.isdigit() or not 1 <= int(part) <= len(node):
                    raise CaseFileError(f"--set {key}: {'.'.join(parts[:i])} has entries 1.."
                                        f"{len(node)}, not {part!r}")
                node = node[int(part) - 1]
            else:
                node = node.setdefault(part, {})
            if not isinstance(node, (dict, list)):
                raise CaseFileError(f"--set {key}: {'.'.join(parts[:i + 1])} is not a table")
        if isinstance(node, list):
            raise CaseFileError(f"--set {key}: name an entry of {'.'.join(parts[:-1])} "
                                f"(1..{len(node)}) and a key")
        node[parts[-1]] = _parse_value(text.strip())
    return doc


def loads(text: str, name: str = "case", base_dir=".", overrides=()) -> dict:
    """The validated case of the TOML ``text`` (see :func:`load`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:  # the message carries line and column
        raise CaseFileError(f"TOML syntax error: {err}") from None
    doc = apply_overrides(doc, overrides)
    case = validate(doc)
    case["name"] = case["name"] or name
    case["base_dir"] = str(base_dir)
    from ..solver import LINEAR_SOLVERS

    if case["solver"]["linear_solver"] not in LINEAR_SOLVERS:
        raise CaseFileError(f"[solver] linear_solver = {case['solver']['linear_solver']!r} is "
                            f"unknown; allowed: {', '.join(sorted(LINEAR_SOLVERS))}")
    return case


def load(path, overrides=()) -> dict:
    """Read, override (``--set``) and validate the case file ``path``; paths inside it are
    relative to its folder. Raises :class:`CaseFileError` (naming the file)."""
    path = Path(path)
    if not path.is_file():
        raise CaseFileError(f"case file {path} does not exist")
    try:
        return loads(path.read_text(), name=path.stem, base_dir=path.parent, overrides=overrides)
    except CaseFileError as err:
        raise CaseFileError(f"{path}: {err}") from None
