"""Machine limits: checks (:mod:`.checks`), automatic weights (:mod:`.auto`), hard limits
as a QP (:mod:`.hard`) and the dispatch by the spec's ``weights`` / ``limits.enforce``
(:mod:`.solve`)."""

from .auto import AutoResult, auto_weights
from .checks import LimitCheck, LimitSet, limit_checks, limit_ratio, limit_set, violations
from .solve import solve_for_limits

__all__ = ["LimitCheck", "LimitSet", "limit_set", "limit_checks", "limit_ratio", "violations",
           "AutoResult", "auto_weights", "HardResult", "solve_hard", "solve_for_limits"]


def __getattr__(name: str):
    """The hard-limit QP (scipy.sparse, clarabel) is loaded on first use, not with the package."""
    if name in ("HardResult", "solve_hard"):
        from . import hard  # noqa: PLC0415 - see above

        return getattr(hard, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
