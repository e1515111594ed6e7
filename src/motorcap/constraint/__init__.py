"""The speed-accuracy constraint (paper Eq. 3), the pseudo index of performance (Eqs. 8-9), the
robot's Fitts indices (Eqs. 4-5) and the conditioning that decides where they hold."""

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
    inverse_abs,
    pseudo_index,
    quasi_static_error,
)
from motorcap.constraint.indices import index_of_difficulty, index_of_performance

__all__ = ["SINGULAR_CONDITION", "ErrorTerms", "PseudoIndex", "error_terms", "generic_position_rank",
           "index_of_difficulty", "index_of_performance", "inverse_abs", "position_condition_number",
           "position_jacobian", "pseudo_index", "quasi_static_error", "regular_condition"]
