"""A small, bounded arithmetic evaluator for matrix entries in specs.

Never Python ``eval``: the expression is parsed with :mod:`ast` and only numbers, names
of parameters and constants, ``+ - * / **``, unary signs, parentheses and a fixed set of
functions are interpreted, in floating point.  Every intermediate result must be finite,
so ``9**9**9`` is refused instead of computed (float overflow), and the expression's
length and nesting depth are bounded.
"""

from __future__ import annotations

import ast
import math
import operator

from ..errors import ExprError

__all__ = ["ExprError", "evaluate", "FUNCTIONS", "CONSTANTS"]

MAX_LENGTH = 500
MAX_DEPTH = 40

FUNCTIONS = {
    "sqrt": math.sqrt, "exp": math.exp, "log": math.log, "log10": math.log10,
    "sin": math.sin, "cos": math.cos, "tan": math.tan, "asin": math.asin,
    "acos": math.acos, "atan": math.atan, "atan2": math.atan2, "sinh": math.sinh,
    "cosh": math.cosh, "tanh": math.tanh, "abs": abs, "min": min, "max": max,
    "hypot": math.hypot,
}
CONSTANTS = {"pi": math.pi, "e": math.e, "tau": math.tau}

_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.Pow: operator.pow}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}


def evaluate(text: str, names: dict[str, float]) -> float:
    """Value of ``text`` with ``names`` (the spec's params) and :data:`CONSTANTS` bound."""
    if len(text) > MAX_LENGTH:
        raise ExprError(f"expression longer than {MAX_LENGTH} characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError) as exc:
        raise ExprError(f"cannot parse expression {text!r}") from exc
    env = {**CONSTANTS, **names}
    return _finite(_eval(tree.body, env, 0), text)


def _finite(value: float, text: str) -> float:
    if not math.isfinite(value):
        raise ExprError(f"expression {text!r} is not finite")
    return value


def _eval(node: ast.AST, env: dict[str, float], depth: int) -> float:
    if depth > MAX_DEPTH:
        raise ExprError(f"expression nested deeper than {MAX_DEPTH} levels")
    if isinstance(node, ast.Constant):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            raise ExprError(f"unsupported constant {node.value!r}")
        return float(node.value)
    if isinstance(node, ast.Name):
        if node.id not in env:
            known = ", ".join(sorted(env)) or "none"
            raise ExprError(f"unknown name {node.id!r} (known: {known})")
        return float(env[node.id])
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        return _UNOPS[type(node.op)](_eval(node.operand, env, depth + 1))
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        left = _eval(node.left, env, depth + 1)
        right = _eval(node.right, env, depth + 1)
        try:
            value = _BINOPS[type(node.op)](left, right)
        except ZeroDivisionError as exc:
            raise ExprError("division by zero") from exc
        except OverflowError as exc:
            raise ExprError("value too large (overflow)") from exc
        if isinstance(value, complex):
            raise ExprError("negative number raised to a fractional power")
        if not math.isfinite(value):
            raise ExprError("value too large (overflow)")
        return value
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
        fn = FUNCTIONS.get(node.func.id)
        if fn is None:
            raise ExprError(f"unknown function {node.func.id!r} (known: {', '.join(sorted(FUNCTIONS))})")
        args = [_eval(a, env, depth + 1) for a in node.args]
        try:
            value = float(fn(*args))
        except (ValueError, TypeError, OverflowError, ZeroDivisionError) as exc:
            raise ExprError(f"{node.func.id}() cannot be evaluated at {args}: {exc}") from exc
        if not math.isfinite(value):
            raise ExprError(f"{node.func.id}() is not finite at {args}")
        return value
    raise ExprError(f"unsupported syntax {type(node).__name__} (only numbers, parameters, "
                    "+ - * / **, parentheses and math functions)")
