"""The case study's design settings: the thesis's bounds (4.3) and design
choices, and the robust design this project settles on
(docs/robust-design.md). The plug-in's file model takes its defaults from
:data:`THESIS_SETTINGS`."""
from __future__ import annotations

import dataclasses
import math

from ..mpc.design import DesignSettings
from ..mpc.tube_design import TubeSettings
from .params import CaseStudy

#: Chapter 4's design of the thesis: bounds of 4.3 (+-1000 mm, +-80 mm/s,
#: +-160 mN), calE shape (100 mm, 40 mm/s) chosen so that nominal DPC is
#: feasible from the thesis's initial state, design bounds |w| <= 2 mm
#: (3.6) and |v| <= 95 / 80 mm (the larger side of (3.3)); an LQR K_aux, if
#: asked for, weighs every state alike.
THESIS_SETTINGS = DesignSettings(
    x_max=(1000.0, 80.0, 1000.0, 80.0),
    u_max=(160.0, 160.0),
    cal_e_shape=(100.0, 40.0, 100.0, 40.0),
    w_bound=(2.0, 2.0),
    v_bound=(95.0, 80.0),
    lqr_q=(1.0, 1.0, 1.0, 1.0),
)

#: The robust design of docs/robust-design.md: chapter 5's with K_aux by LMI
#: (decay 0.95) and a design bound |v| <= 0.5 mm (the thesis's bounds make
#: it empty).
ROBUST_SETTINGS = dataclasses.replace(THESIS_SETTINGS, robust=True, kaux="lmi",
                                      kaux_decay=0.95, cal_e_shape=(100.0, 40.0, 100.0, 40.0),
                                      v_bound=(0.5, 0.5))


#: Chapter 4's design for M agents on a spring graph (docs/dpc.md, "M agents
#: and graphs"): the thesis's, with a calE of (20 mm, 40 mm/s) and K_aux by the
#: LMI with decay 0.8. With the thesis's (100 mm, 40 mm/s) an agent with two
#: neighbours cannot hold their tubes: each neighbour's position error of
#: 100 mm kicks its velocity by 0.32 of calE's 40 mm/s in the first step
#: alone, whatever K_aux (the design report says so); a smaller position
#: side lets the per-agent small-gain test (4.6) pass for chains and rings
#: of any length (sum_j mu_ij about 0.56 < 0.95).
AGENTS_SETTINGS = dataclasses.replace(THESIS_SETTINGS, cal_e_shape=(20.0, 40.0, 20.0, 40.0),
                                      kaux_decay=0.8)


def trapezoid_error_mm(case: CaseStudy, tau_s: float, sample_period_s: float, age_s: float,
                       x_max: tuple[float, ...] = THESIS_SETTINGS.x_max,
                       u_max: tuple[float, ...] = THESIS_SETTINGS.u_max
                       ) -> tuple[float, float]:
    """Bounds on the error of integrating a cart's known velocity by the
    trapezoid rule on samples ``sample_period_s`` apart: (one estimate update,
    over tau; the first estimate, over ``age_s``), in mm per axis.

    On an interval of length h the rule's error is at most h^2/8 |Δa| for a
    jump Δa of the acceleration inside it (an input that changes) plus
    h^3/12 J for an acceleration that is otherwise J-Lipschitz. An input
    changes once per tau and moves by at most 2 u_max, so |Δa| <= 2 u_max / m;
    between changes J <= (k 2 v_max + h_d 2 a_max) / m with
    a_max = (u_max + k 2 x_max + h_d 2 v_max) / m (spring k, damper h_d, the
    other cart within the bounds too). An update spans tau / h intervals with
    one input change; the first estimate age_s / h intervals with
    ceil(age_s / tau) + 1 changes.
    """
    m = min(case.masses_kg)
    k, hd = case.spring.k_el, case.spring.h
    h = sample_period_s
    v_max, p_max, f_max = x_max[1], x_max[0], u_max[0]
    jump = h * h / 8 * 2 * f_max / m
    a_max = (f_max + k * 2 * p_max + hd * 2 * v_max) / m
    smooth = h ** 3 / 12 * (k * 2 * v_max + hd * 2 * a_max) / m
    update = jump + math.ceil(tau_s / h - 1e-9) * smooth
    first = (math.ceil(age_s / tau_s - 1e-9) + 1) * jump + math.ceil(age_s / h - 1e-9) * smooth
    return update, first


def tube_settings(case: CaseStudy, tau_s: float, sample_period_s: float, *,
                  E_half: tuple[float, ...] = (20.0, 5.0, 20.0, 5.0), age_s: float = 0.5,
                  L: float | None = None) -> TubeSettings:
    """The output-feedback tube design at the case study's real noise: the
    boxes of w (3.6) and v (3.3) themselves, the bounds of 4.3, and the
    trapezoid rule's error bound (:func:`trapezoid_error_mm`)."""
    nz = case.noise
    update, first = trapezoid_error_mm(case, tau_s, sample_period_s, age_s)
    return TubeSettings(x_max=THESIS_SETTINGS.x_max, u_max=THESIS_SETTINGS.u_max,
                        w_low=tuple(nz.w_low), w_high=tuple(nz.w_high),
                        v_low=tuple(nz.v_low), v_high=tuple(nz.v_high), E_half=E_half,
                        age_s=age_s, odometry_mm=(update, update),
                        first_odometry_mm=(first, first), L=L)
