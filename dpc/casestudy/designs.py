"""The case study's design settings: the thesis's bounds (4.3) and design
choices, and the robust design this project settles on
(docs/robust-design.md). The plug-in's file model takes its defaults from
:data:`THESIS_SETTINGS`."""
from __future__ import annotations

import dataclasses

from ..mpc.design import DesignSettings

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
