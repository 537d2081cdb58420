"""Count the imports inside functions that reach back into gltrack (issue 10's figure).

    python scripts/count_function_imports.py [gltrack]
"""

from __future__ import annotations

import ast
import pathlib
import sys


def function_imports(root: pathlib.Path) -> list[tuple[str, int, str]]:
    found = set()
    for f in sorted(root.rglob("*.py")):
        for fn in ast.walk(ast.parse(f.read_text())):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("gltrack")):
                    found.add((str(f), node.lineno, "." * node.level + (node.module or "")))
                elif isinstance(node, ast.Import) and any(a.name.startswith("gltrack") for a in node.names):
                    found.add((str(f), node.lineno, node.names[0].name))
    return sorted(found)


if __name__ == "__main__":
    rows = function_imports(pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "gltrack"))
    for f, line, mod in rows:
        print(f"{f}:{line}: {mod}")
    print(len(rows))
