"""No function of the library is longer than 80 lines, its docstring included and its argument table aside.

Complexity is capped by ruff's C901 (``[tool.ruff.lint.mccabe]`` in pyproject.toml); length is capped here, on the
source with ``ast``. A function's lines run from its first decorator to its last line; the ``Args:`` (or
``Arguments:``, ``Parameters:``, ``Attributes:``) section of its docstring, a table that grows with the
signature, does not count.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = (ROOT / "landscape_gym", ROOT / "callbacks")
MAX_LINES = 80
TABLE_HEADS = ("Args:", "Arguments:", "Parameters:", "Attributes:")


def argument_table_lines(docstring: str | None) -> int:
    """Lines of a docstring's argument-table sections: the head and its indented (or blank) lines after it."""
    n, indent = 0, None
    inside = False
    for line in (docstring or "").splitlines():
        text = line.strip()
        if text in TABLE_HEADS:
            inside, indent = True, None
            n += 1
            continue
        if inside:
            if not text:
                n += 1
                continue
            depth = len(line) - len(line.lstrip())
            indent = depth if indent is None else indent
            if depth < indent:
                inside = False
                continue
            n += 1
    return n


def counted_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    first = min([d.lineno for d in node.decorator_list] + [node.lineno])
    return node.end_lineno - first + 1 - argument_table_lines(ast.get_docstring(node))


def long_functions() -> list[str]:
    found = []
    for folder in FOLDERS:
        for path in sorted(folder.rglob("*.py")):
            for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and counted_lines(node) > MAX_LINES:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({counted_lines(node)} lines)")
    return found


def test_no_function_is_longer_than_80_lines():
    too_long = long_functions()
    assert not too_long, f"functions over {MAX_LINES} lines (split them): {too_long}"


@pytest.mark.parametrize("doc, expected", [
    (None, 0),
    ("One line.", 0),
    ("Summary.\n\nArgs:\n    a: the first.\n        More about a.\n\n    b: the second.\n\nReturns the sum.", 6),
    ("Summary.\n\nAttributes:\n    x: a field.\nExample:\n    >>> 1", 2),
])
def test_the_argument_table_is_what_is_left_aside(doc, expected):
    assert argument_table_lines(doc) == expected
