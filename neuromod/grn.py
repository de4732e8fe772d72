"""Gene regulatory network (placeholder kernel; the full module comes with the GRN issue).

The SARSA kernel calls ``_grn_steps`` and ``_grn_outputs`` with these exact
signatures; keep them when this module grows.
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_INPUTS = 3
N_OUTPUTS = 4


@njit(cache=True)
def _grn_steps(W, conc, n_inputs, inputs, delta, n_steps, scratch):
    """Advance ``conc`` in place by ``n_steps`` Euler steps with the inputs held.

    W is E - I with zero columns for outputs (they do not regulate) and zero
    rows for inputs (they are not regulated); scratch has the length of conc.
    """
    n = conc.shape[0]
    for i in range(n_inputs):
        conc[i] = inputs[i]
    rate = delta / n
    for _ in range(n_steps):
        total = 0.0
        for j in range(n_inputs, n):
            acc = 0.0
            for k in range(n):
                acc += W[j, k] * conc[k]
            value = conc[j] + rate * acc
            if value < 0.0:
                value = 0.0
            scratch[j] = value
            total += value
        if total > 0.0:
            for j in range(n_inputs, n):
                conc[j] = scratch[j] / total
        else:
            for j in range(n_inputs, n):
                conc[j] = scratch[j]


@njit(cache=True)
def _grn_outputs(conc, first_output, params):
    """alpha, gamma, lambda = C / (C + C_threshold) into ``params`` (0 when both are 0)."""
    threshold = conc[first_output + 3]
    for i in range(3):
        c = conc[first_output + i]
        denom = c + threshold
        params[i] = c / denom if denom > 0.0 else 0.0
