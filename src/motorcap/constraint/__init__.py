"""The speed-accuracy constraint (paper Eq. 3), the pseudo index of performance (Eqs. 8-9), the
robot's Fitts indices (Eqs. 4-5) and the conditioning that decides where they hold.

Names are imported on first use (PEP 562), so that the Fitts indices, which need no robot,
load without the dynamics (``motorcap fitts``)."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_WHERE = {
    "SINGULAR_CONDITION": "conditioning", "generic_position_rank": "conditioning",
    "position_condition_number": "conditioning", "position_jacobian": "conditioning",
    "regular_condition": "conditioning",
    "ErrorTerms": "error", "PseudoIndex": "error", "error_terms": "error", "inverse_abs": "error",
    "pseudo_index": "error", "quasi_static_error": "error",
    "index_of_difficulty": "indices", "index_of_performance": "indices",
}

__all__ = ["SINGULAR_CONDITION", "ErrorTerms", "PseudoIndex", "error_terms", "generic_position_rank",
           "index_of_difficulty", "index_of_performance", "inverse_abs", "position_condition_number",
           "position_jacobian", "pseudo_index", "quasi_static_error", "regular_condition"]


def __getattr__(name: str) -> Any:
    if name in _WHERE:
        value = getattr(importlib.import_module(f"motorcap.constraint.{_WHERE[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'motorcap.constraint' has no attribute {name!r}")


def __dir__() -> list[str]:
    return list(__all__)


if TYPE_CHECKING:
    from motorcap.arrays import inverse_abs
    from motorcap.constraint.conditioning import (
        SINGULAR_CONDITION,
        generic_position_rank,
        position_condition_number,
        position_jacobian,
        regular_condition,
    )
    from motorcap.constraint.error import (
        ErrorTerms,
        PseudoIndex,
        error_terms,
        pseudo_index,
        quasi_static_error,
    )
    from motorcap.constraint.indices import index_of_difficulty, index_of_performance
