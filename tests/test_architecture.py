"""The library's shape (issue #31): no function over 60 lines or with more than 8 parameters.

Every function and method under ``src/rsfix`` is read with :mod:`ast`.  A function's length is the
lines of its ``def`` (``end_lineno - lineno + 1``: signature, docstring and body; decorators not
counted); its parameters are the positional, keyword-only, ``*args`` and ``**kwargs`` ones (each of the
last two counted once), a method's ``self`` or ``cls`` not counted.  Exempt: the CLI's argparse
parser-building code, the functions of ``rsfix/_cli/`` named ``add_*`` or ``build_*`` or with
``parser`` in their name.
"""

from __future__ import annotations

import ast
from pathlib import Path

#: The longest a function may be, in lines of its def.
MAX_LINES = 60
#: The most parameters a function may take.
MAX_PARAMETERS = 8

#: The library's source, beside the tests.
SRC = Path(__file__).resolve().parents[1] / "src" / "rsfix"


def _is_parser_code(path: Path, name: str) -> bool:
    """A function of the CLI that builds its argparse parsers."""
    return path.relative_to(SRC).parts[0] == "_cli" and (
        name.startswith(("add_", "build_")) or "parser" in name)


def _parameter_count(fn: ast.FunctionDef | ast.AsyncFunctionDef, in_class: bool) -> int:
    """Positional, keyword-only, ``*args`` and ``**kwargs`` (one each); a method's ``self``/``cls`` not counted."""
    a = fn.args
    positional = [*a.posonlyargs, *a.args]
    static = any(isinstance(d, ast.Name) and d.id == "staticmethod" for d in fn.decorator_list)
    if in_class and not static and positional and positional[0].arg in ("self", "cls"):
        positional = positional[1:]
    return len(positional) + len(a.kwonlyargs) + (a.vararg is not None) + (a.kwarg is not None)


def _functions(tree: ast.AST):
    """``(qualified name, node, in_class)`` of every function and method, nested ones included."""
    def walk(node, prefix: str, in_class: bool):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                yield name, child, in_class
                yield from walk(child, f"{name}.", False)
            elif isinstance(child, ast.ClassDef):
                yield from walk(child, f"{prefix}{child.name}.", True)
            else:
                yield from walk(child, prefix, in_class)
    yield from walk(tree, "", False)


def offenders() -> list[str]:
    """``path:line name: what is too much`` of every function over the limits, outside the parser code."""
    found = []
    for path in sorted(SRC.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for name, fn, in_class in _functions(tree):
            if _is_parser_code(path, fn.name):
                continue
            lines = fn.end_lineno - fn.lineno + 1
            params = _parameter_count(fn, in_class)
            too_much = ([f"{lines} lines"] if lines > MAX_LINES else []) + \
                ([f"{params} parameters"] if params > MAX_PARAMETERS else [])
            if too_much:
                found.append(f"{path.relative_to(SRC.parent)}:{fn.lineno} {name}: {', '.join(too_much)}")
    return found


def test_functions_are_short_and_take_few_parameters():
    bad = offenders()
    assert not bad, (f"functions over {MAX_LINES} lines or {MAX_PARAMETERS} parameters (split them into named "
                     "steps, or group parameters that travel together in a frozen dataclass):\n  "
                     + "\n  ".join(bad))


def test_the_checker_counts_as_stated():
    src = (
        "def f(a, b=1, *args, c, d=2, **kw):\n    pass\n"
        "class C:\n"
        "    def m(self, a, b):\n        pass\n"
        "    @staticmethod\n    def s(self, a):\n        pass\n"
        "    @classmethod\n    def k(cls, a):\n        pass\n"
    )
    got = {name: (_parameter_count(fn, in_class), fn.end_lineno - fn.lineno + 1)
           for name, fn, in_class in _functions(ast.parse(src))}
    assert got == {"f": (6, 2), "C.m": (2, 2), "C.s": (2, 2), "C.k": (1, 2)}
