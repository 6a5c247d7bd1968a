"""The Rerun arena of a run (the ``rerun_arena.json`` attachment that
``netsim replay`` and ``--live`` draw): the bodies, the spring, each agent's
tube Z around its nominal state, plans, goals and limits (see
:class:`netsim.views.converter.RerunConverter`)."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..casestudy.carts import SpringGraph
from ..casestudy.params import CaseStudy
from ..mpc.design import Design
from ..mpc.paths import Waypoints


def arena(design: Design, case: CaseStudy, robots: list[str],
          goals: Waypoints | None = None) -> dict[str, Any]:
    """The arena of ``robots`` (one per agent) around the equilibrium of
    ``case``'s spring graph, with ``design``'s tubes and limits."""
    graph = SpringGraph.of(case)
    eq = graph.equilibrium()
    st = design.settings
    # the bounds' square, grown to hold a graph that rests beyond it (a ring of 20)
    half = max(float(st.x_max[0]), float(np.max(np.abs(eq))) + 0.2 * float(st.x_max[0]))
    spec: dict[str, Any] = {
        "half_size": half,
        "bodies": [{"name": robot, "topic": f"/{robot}/state", "field": "x", "x": 0,
                    "y": 2, "offset": eq[i].tolist()} for i, robot in enumerate(robots)],
        "links": [[s.i, s.j] for s in graph.springs], "tubes": [], "plans": [],
        "goals": [], "limits": {"position_mm": float(st.x_max[0]),
                                "velocity_mm_s": float(st.x_max[1]),
                                "force_mN": float(st.u_max[0])}}
    for i, a in enumerate(design.agents):
        ctrl = f"/ctrl{i + 1}/plan"
        if a.Z is not None:
            spec["tubes"].append({"name": f"tube{i + 1}", "topic": ctrl, "field": "x_hat",
                                  "x": 0, "y": 2, "offset": eq[i].tolist(),
                                  "polygon": a.Z.projection_polygon(0, 2).tolist()})
        spec["plans"].append({"name": f"plan{i + 1}", "topic": ctrl, "field": "x_plan",
                              "offset": eq[i].tolist()})
        if goals is not None:
            spec["goals"].append({"name": f"goal{i + 1}",
                                  "times_s": list(goals.times_s),
                                  "positions": [(eq[i] + p[i]).tolist()
                                                for p in goals.positions]})
    return spec
