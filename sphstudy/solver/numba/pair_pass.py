"""Which walk sums a pair pass: each pair once (sphstudy.solver.numba.pairs_once) where no neighbour lists are kept
or read, else the gather of sphstudy.solver.numba.step.pair_sums."""
from __future__ import annotations

from .pairs_once import once_scratch, pairs_once
from .step import pair_sums


def pair_pass(solver, sorted_fields, cells, smoothing, density_only, delta_hc, grad, renormalise, list_mode=0,
              lists=None) -> None:
    """Paper Eqs. (1)-(2), or Eq. (1) with the delta-SPH term alone with ``density_only`` (pair_sums's arguments),
    at the cell order ``cells`` (build_cells) into the solver's acc_p, acc_v, drho, min_r2 and grad_rho.
    ``smoothing``: Solver.sorted_h's (sh, sreach, reach).  ``SolverSettings.pairs_once`` False keeps the gather
    everywhere (the reference the tests hold the other walk to)."""
    s = solver.settings
    order, cell_start, cell_sorted, _ = cells
    sh, sreach, reach = smoothing
    k_code, v_code, _ = solver.codes
    if s.pairs_once and list_mode == 0:
        rows = solver.p.pos.shape[0]
        if solver.once_scratch is None or solver.once_scratch.shape[0] != rows:
            solver.once_scratch = once_scratch(rows)
        pairs_once(*sorted_fields, cell_start, cell_sorted, solver._ncell, reach, solver._periodic, solver._len,
                   k_code, v_code, s.h, s.support, sh, sreach, s.mu, s.beta_max, solver.wall_code, delta_hc,
                   density_only, grad, solver.grad_rho, renormalise, order, solver.acc_p, solver.acc_v, solver.drho,
                   solver.min_r2, solver.once_scratch)
        return
    pair_sums(*sorted_fields, cell_start, cell_sorted, solver._ncell, reach, solver._periodic, solver._len, k_code,
              v_code, s.h, s.support, sh, sreach, s.mu, s.beta_max, solver.wall_code, delta_hc, density_only, grad,
              solver.grad_rho, renormalise, order, solver.acc_p, solver.acc_v, solver.drho, solver.min_r2, list_mode,
              *(lists or solver._no_lists))
