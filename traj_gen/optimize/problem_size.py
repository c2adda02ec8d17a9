"""The IPOPT problem-size tally (thesis Table 4.1) computed from a Pyomo model.

Counted as Ipopt reports it after Pyomo's NL writer and Ipopt's own preprocessing: only
unfixed variables referenced by the active objective/constraints count, variables whose
lower and upper bounds are equal are removed (``fixed_variable_treatment make_parameter``),
constraints without any unfixed variable are dropped (as the NL writer does), and a bound
beyond +-1e19 is no bound (``nlp_lower_bound_inf``/``nlp_upper_bound_inf``).
"""

from __future__ import annotations

import numpy as np
import pyomo.environ as pe

from traj_gen.optimize.backends.base import ModelIndex

_INF = 1e19


def problem_size(model: pe.ConcreteModel, index: ModelIndex | None = None) -> dict[str, int]:
    """Ipopt's tally: variables by bound type, equalities, inequalities by bound type."""
    idx = index if index is not None else ModelIndex.build(model)
    lb, ub = idx.var_bounds()
    keep = ~(np.isfinite(lb) & (lb == ub))
    has_lb, has_ub = (lb > -_INF)[keep], (ub < _INF)[keep]
    glo, ghi = idx.con_bounds()
    eq = np.isfinite(glo) & (glo == ghi)
    c_lb, c_ub = (glo > -_INF)[~eq], (ghi < _INF)[~eq]
    return {
        "variables": int(keep.sum()),
        "variables_only_lower": int((has_lb & ~has_ub).sum()),
        "variables_lower_and_upper": int((has_lb & has_ub).sum()),
        "variables_only_upper": int((~has_lb & has_ub).sum()),
        "equality_constraints": int(eq.sum()),
        "inequality_constraints": int((~eq).sum()),
        "inequality_only_lower": int((c_lb & ~c_ub).sum()),
        "inequality_lower_and_upper": int((c_lb & c_ub).sum()),
        "inequality_only_upper": int((~c_lb & c_ub).sum()),
    }
