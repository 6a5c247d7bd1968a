"""The design report (what ``netsim design`` prints): which set is empty and
by how much, then the size of every set, K_aux and the spectral radii, s and
alpha, per agent."""
from __future__ import annotations

import numpy as np

from . import sets
from .design import Design


def _row(values: np.ndarray) -> str:
    return " ".join(f"{v:10.3f}" for v in values)


def _inputs(names: tuple[str, ...], values: np.ndarray) -> str:
    """``Fx     1.000  Fy     2.000``: one entry per input of an agent."""
    return "  ".join(f"{name} {v:9.3f}" for name, v in zip(names, values))


def report(d: Design) -> str:
    """The design report: sizes (support values along the axes) of every set,
    K_aux and spectral radii, s and alpha; problems first."""
    st = d.settings
    lay = d.model.layout
    lines = [
        f"DPC design ({'robust networked, chapter 5' if st.robust else 'nominal, chapter 4'}), "
        f"{len(d.agents)} agents, tau = {d.model.tau_s} s"
    ]
    if d.problems:
        lines.append("INFEASIBLE:")
        lines += [f"  - {p}" for p in d.problems]
    else:
        lines.append("feasible: every set non-empty")
    lines += [f"note: {n}" for n in d.notes]
    lines.append(
        f"K_aux ({st.kaux}): rho(F) = {d.kaux.rho_F:.4f}, rho(F_ii) = "
        + ", ".join(f"{r:.4f}" for r in d.kaux.rho_Fii)
        + (f", LMI margin {d.kaux.lmi_min_eig:.2e}" if d.kaux.lmi_min_eig is not None else "")
    )
    lines.append(
        f"P0 (4.15) margin {d.terminal.margin:.2e}; M^P = {np.round(d.M_P, 4).tolist()}, "
        f"l = {np.round(d.l, 4).tolist()}; terminal scale lambda = {d.terminal_scale:.4f}"
    )
    if st.robust:
        unit = lay.position_unit
        lines.append(f"design bounds: |w| <= {list(st.w_bound)} {unit}, "
                     f"|v| <= {list(st.v_bound)} {unit}")
    header = f"  {'set':8s} " + " ".join(f"{label:>10s}" for label in lay.state_labels)
    unit = lay.input_unit
    for a in d.agents:
        lines.append(f"agent {a.index + 1}: K = {np.round(a.K, 4).tolist()}")
        lines.append(
            f"  Rakovic: alpha = {a.mrpi.alpha}, s = {a.mrpi.s}, epsilon = {a.mrpi.epsilon:.3g}; "
            f"Z template: {a.Z.A.shape[0]} facets"
        )
        lines.append(header)
        rows = [
            ("W", a.W),
            ("Z", a.Z),
            ("calE", a.cal_e),
            ("E", a.E),
            ("Xhat", a.X_hat),
            ("Xf", a.X_f),
        ]
        if a.noise_tube is not None:
            rows.insert(2, ("D", a.noise_tube))
        for label, S in rows:
            if S is None:
                lines.append(f"  {label:8s} {'(empty)':>10s}")
                continue
            empty = isinstance(S, sets.Box) and S.is_empty
            lines.append(f"  {label:8s} " + _row(S.axis_extents()[1])
                         + ("  EMPTY" if empty else ""))
        kz = a.Z.linear_map(a.K).axis_extents()[1]
        lines.append(f"  {'KZ':8s} {_inputs(lay.input_labels, kz)} {unit}")
        lines.append(f"  {'Uhat':8s} {_inputs(lay.input_labels, a.U_hat.upper)} {unit}"
                     + ("  EMPTY" if a.U_hat.is_empty else ""))
        if a.U is not None:
            lines.append(f"  {'U=KE':8s} {_inputs(lay.input_labels, a.U.axis_extents()[1])} "
                         f"{unit}")
    return "\n".join(lines)
