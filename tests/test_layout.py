"""Size limits of the package's sources (issue 13): no module under ``clot_fenicsx/`` over
500 lines, no function or method over 80 lines (``end_lineno - lineno + 1`` of its ``def``,
decorators not counted). Cheap and MPI-safe (reads files only).
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "clot_fenicsx"

MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80


def _modules():
    files = sorted(PACKAGE.rglob("*.py"))
    assert files, f"no module found under {PACKAGE}"
    return files


def _functions(tree: ast.AST, prefix: str = ""):
    """(qualified name, first line, number of lines) of every function and method."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            name = prefix + node.name
            if not isinstance(node, ast.ClassDef):
                yield name, node.lineno, node.end_lineno - node.lineno + 1
            yield from _functions(node, name + ".")
        else:
            yield from _functions(node, prefix)


def long_functions() -> dict[tuple[str, str], tuple[int, int]]:
    """(module path relative to the package, qualified name) -> (first line, lines) of every
    function longer than :data:`MAX_FUNCTION_LINES`."""
    out = {}
    for path in _modules():
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for name, line, n in _functions(tree):
            if n > MAX_FUNCTION_LINES:
                out[(path.relative_to(PACKAGE).as_posix(), name)] = (line, n)
    return out


def test_no_module_over_500_lines():
    long = {path.relative_to(PACKAGE).as_posix(): n for path in _modules()
            if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, (f"modules over {MAX_MODULE_LINES} lines (split them along their jobs): "
                      + ", ".join(f"clot_fenicsx/{p} ({n})" for p, n in sorted(long.items())))


def test_no_function_over_80_lines():
    long = long_functions()
    assert not long, (f"functions over {MAX_FUNCTION_LINES} lines (split them): " + "; ".join(
        f"clot_fenicsx/{p}:{line} {name} ({n} lines)"
        for (p, name), (line, n) in sorted(long.items())))
