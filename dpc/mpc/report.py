"""The design report (what ``netsim design`` prints): which set is empty and
by how much, then the size of every set, K_aux and the spectral radii, s and
alpha, per agent."""
from __future__ import annotations

import functools

import numpy as np

from . import sets
from .design import Design
from .tube_design import TubeDesign


def _row(values: np.ndarray) -> str:
    return " ".join(f"{v:10.3f}" for v in values)


def _inputs(names: tuple[str, ...], values: np.ndarray) -> str:
    """``Fx     1.000  Fy     2.000``: one entry per input of an agent."""
    return "  ".join(f"{name} {v:9.3f}" for name, v in zip(names, values))


def _mp(d: Design) -> str:
    """M^P and l in full for up to four agents; for more, their ranges (the
    largest neighbours' sum of mu_ij, by agent)."""
    M = len(d.agents)
    if M <= 4:
        return f"M^P = {np.round(d.M_P, 4).tolist()}, l = {np.round(d.l, 4).tolist()}"
    sums = d.M_P.sum(axis=1) + 1.0
    k = int(np.argmax(sums))
    return (f"M^P ({M} x {M}): largest sum_j mu_ij {sums[k]:.4f} (agent {k + 1}), "
            f"l in [{float(np.min(d.l)):.4f}, {float(np.max(d.l)):.4f}]")


@functools.singledispatch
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
        f"P0 (4.15) margin {d.terminal.margin:.2e}; {_mp(d)}; terminal scale lambda = "
        f"{d.terminal_scale:.4f}"
    )
    if st.robust:
        unit = lay.position_unit
        lines.append(f"design bounds: |w| <= {list(st.w_bound)} {unit}, "
                     f"|v| <= {list(st.v_bound)} {unit}")
    header = f"  {'set':8s} " + " ".join(f"{label:>10s}" for label in lay.state_labels)
    unit = lay.input_unit
    for a in d.agents:
        lines.append(f"agent {a.index + 1}: K = {np.round(a.K, 4).tolist()}")
        if a.mrpi is None or a.Z is None:     # its tube design failed (a problem above)
            lines.append("  no tube: its design stopped at a problem listed above")
            continue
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


@report.register
def _tube_report(d: TubeDesign) -> str:
    """Output-feedback tube DPC's report: the noise boxes it covers, the
    tube on the true state and on the input, the tightened sets and their
    room, per agent; problems first."""
    st = d.tube
    assert st is not None and d.error is not None
    lay = d.model.layout
    lines = [f"DPC design (output-feedback tube, on the true state), {len(d.agents)} agents, "
             f"tau = {d.model.tau_s} s"]
    if d.problems:
        lines.append("INFEASIBLE:")
        lines += [f"  - {p}" for p in d.problems]
    else:
        lines.append("feasible: every set non-empty")
    lines += [
        "noise boxes the guarantee covers (per agent):",
        f"  w in [{_row(np.asarray(st.w_low))}] .. [{_row(np.asarray(st.w_high))}] mm per step",
        f"  v in [{_row(np.asarray(st.v_low))}] .. [{_row(np.asarray(st.v_high))}] mm",
        f"  measurements up to {st.age_s} s old ({d.age_steps} steps of w since the sample);"
        f" older ones are not used",
        f"  known displacement error <= {_row(np.asarray(st.odometry_mm))} mm per update, "
        f"<= {_row(np.asarray(st.first_odometry_mm or st.odometry_mm))} mm at the start",
        f"  delta = xhat - xtilde in E = +-[{_row(np.asarray(st.E_half))}]",
        f"observer gain L = {d.L}, K_aux by the LMI with decay {d.settings.kaux_decay} "
        "(room left to the nominal problem by (decay, L): "
        + ", ".join(f"({dec:g}, {L:g}): {100 * r:.1f} %" for dec, L, r in d.candidates) + ")",
        f"K_aux: rho(F) = {d.kaux.rho_F:.4f}; error system rho(Phi) = {d.error.rho:.4f}",
        "the tube bounds every set the error reaches from the start (xhat(0) = x(0)), "
        "so it holds from the first step on",
    ]
    for i, (a, t) in enumerate(zip(d.agents, d.tubes)):
        lines.append(f"agent {i + 1}:")
        lines.append(f"  {'':28s}" + "".join(f"{lab:>11s}" for lab in lay.state_labels))
        lines.append(f"  {'S (x - xhat) upper':28s}{_row(t.S_high)}")
        lines.append(f"  {'S (x - xhat) lower':28s}{_row(t.S_low)}")
        lines.append(f"  {'minimal RPI upper':28s}{_row(t.mrpi_S_high)}")
        if a.X_hat is not None:
            lines.append(f"  {'Xhat = X - S upper':28s}{_row(a.X_hat.upper)}")
            lines.append(f"  {'Xhat = X - S lower':28s}{_row(a.X_hat.lower)}")
        lines.append(f"  K (s - P e) in [{_inputs(lay.input_labels, t.u_low)}] .. "
                     f"[{_inputs(lay.input_labels, t.u_high)}] {lay.input_unit}")
        if a.U_hat is not None:
            lines.append(f"  Uhat = U - K Z^u: [{_inputs(lay.input_labels, a.U_hat.lower)}] .. "
                         f"[{_inputs(lay.input_labels, a.U_hat.upper)}] {lay.input_unit}")
        lines.append(f"  position-estimation error e in [{_row(t.e_low)}] .. [{_row(t.e_high)}]"
                     f" {lay.position_unit}")
    return "\n".join(lines)


def kept_report(d: Design) -> str:
    """:func:`report`, made once per design and kept on it: a design never
    changes after it is built, and every run of it attaches its report to
    the log (about 25 support LPs and 30 ms a run of 6.4, most of a warm
    run's set-up before this)."""
    text = d.__dict__.get("_report")
    if text is None:
        text = d.__dict__["_report"] = report(d)
    return text
