"""The E-PUCK replica: unicycles driven by the firmware's feedback
linearisation, virtually coupled by springs and dampers (thesis 2.3, 3.3.2,
Appendix A).

Each robot is a unicycle (2.1) whose wheel speeds are set every 10 ms by the
firmware loop of Appendix A: from the commanded velocity of the point P, eps
ahead of the axle, it computes (v, omega) by (2.3) with its own heading
estimate, turns them into wheel speeds in steps/s (``floor``), saturates them
at +-1000 steps/s, and integrates its heading estimate with the commanded
omega. Between firmware ticks the wheel speeds are constant, so the pose moves
along an exact arc.

The virtual spring and damper (3.13) are software: in ``"force"`` mode the
input is the forces F (mN) the controllers ask for, and the commanded
velocity of P obeys v_P' = (spring + damper + F) / m, integrated at the
firmware rate (semi-implicit Euler) with the springs acting between the robots'
P points. In ``"velocity"`` mode the input is the commanded velocity of P
itself (the open-loop tests of 3.2).

State per robot (8 entries): x, y (axle centre, mm), theta (rad), the
firmware's heading estimate theta_est, the commanded P velocity vPx, vPy
(mm/s), and the current wheel speeds s_L, s_R (steps/s).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from netsim import ConfigurationError, Plant, Simulation

from .carts import SpringGraph
from .params import EpuckParams

STATE_PER_ROBOT = 8
X, Y, TH, TH_EST, VPX, VPY, SL, SR = range(STATE_PER_ROBOT)


class EpuckReplica(Plant):
    """N E-PUCK robots with virtual spring-damper coupling along ``graph``.

    Parameters
    ----------
    sim : Simulation
    graph : SpringGraph
        Masses and springs of the virtual coupling (one cart per robot).
    p0 : array (N, 2)
        Initial positions of the points P, mm.
    theta0 : sequence of float
        Initial headings, rad (chapter 7: facing each other pi/2 and 0, or both 0).
    epuck : EpuckParams
    mode : {"force", "velocity"}
        What the input is: forces F (mN, 2 per robot) or P velocities (mm/s).
    heading : {"firmware", "true"}
        The heading the linearisation uses: the firmware's own estimate
        (Appendix A, line 108), or the true heading (a host that tracks it).
    v0 : array (N, 2), optional
        Initial commanded P velocities (zero, as in chapter 7).
    u0 : array (2N,), optional
        Input held from the start (the first firmware tick, at t = 0, uses it).
    tick_offset_s : float
        Time of the first firmware tick (ticks at offset + k * inner_loop_s).
    """

    def __init__(
        self,
        sim: Simulation,
        graph: SpringGraph,
        p0: Any,
        theta0: Sequence[float],
        epuck: EpuckParams | None = None,
        mode: str = "force",
        heading: str = "firmware",
        v0: Any = None,
        u0: Any = None,
        tick_offset_s: float = 0.0,
        name: str = "epucks",
    ) -> None:
        if mode not in ("force", "velocity"):
            raise ConfigurationError(f"mode must be 'force' or 'velocity', got {mode!r}")
        if heading not in ("firmware", "true"):
            raise ConfigurationError(f"heading must be 'firmware' or 'true', got {heading!r}")
        self.graph = graph
        self.epuck = epuck or EpuckParams()
        self.mode = mode
        self.heading = heading
        self.n_robots = graph.n_carts
        p0 = np.asarray(p0, dtype=float).reshape(self.n_robots, 2)
        theta0 = np.asarray(theta0, dtype=float).reshape(self.n_robots)
        v0 = np.zeros((self.n_robots, 2)) if v0 is None else np.asarray(v0, float).reshape(-1, 2)
        eps = self.epuck.eps_mm
        x0 = np.zeros((self.n_robots, STATE_PER_ROBOT))
        x0[:, X] = p0[:, 0] - eps * np.cos(theta0)
        x0[:, Y] = p0[:, 1] - eps * np.sin(theta0)
        x0[:, TH] = theta0
        x0[:, TH_EST] = theta0
        x0[:, VPX : VPY + 1] = v0
        self.tick_offset_s = tick_offset_s
        self.ticks = 0
        self.saturated_ticks = 0
        self.max_abs_steps_s = 0.0
        super().__init__(sim, name, x0.reshape(-1), 2 * self.n_robots, u0)
        self._masses = list(graph.masses_kg)
        self._springs = [
            (sp.i, sp.j, sp.params.k_el, sp.params.h, sp.params.l0_mm) for sp in graph.springs
        ]
        # The robots' wheel speeds for the state at t = 0 come from a first tick.
        self.x = self._tick(self.x, self.u)

    # -- geometry -----------------------------------------------------------
    def p_positions(self, x: np.ndarray | None = None) -> np.ndarray:
        """Positions of the points P, (N, 2) mm (now, or of state ``x``)."""
        s = (self.state if x is None else x).reshape(self.n_robots, STATE_PER_ROBOT)
        eps = self.epuck.eps_mm
        # (columns written in place: column_stack's per-array checks cost more on 2 robots)
        out = np.empty((self.n_robots, 2))
        out[:, 0] = s[:, X] + eps * np.cos(s[:, TH])
        out[:, 1] = s[:, Y] + eps * np.sin(s[:, TH])
        return out

    def p_velocity(self, x: np.ndarray | None = None) -> np.ndarray:
        """Velocity of the points P, (N, 2) mm/s, from the wheel speeds (2.2)."""
        s = (self.state if x is None else x).reshape(self.n_robots, STATE_PER_ROBOT)
        v, w = self._body_speeds(s[:, SL], s[:, SR])
        th, eps = s[:, TH], self.epuck.eps_mm
        out = np.empty((self.n_robots, 2))
        out[:, 0] = v * np.cos(th) - eps * w * np.sin(th)
        out[:, 1] = v * np.sin(th) + eps * w * np.cos(th)
        return out

    def commanded_velocity(self) -> np.ndarray:
        """Commanded P velocities (N, 2), mm/s."""
        s = self.state.reshape(self.n_robots, STATE_PER_ROBOT)
        return s[:, VPX:VPY + 1].copy()       # (VPY follows VPX: a slice, not an index list)

    def cart_state(self) -> np.ndarray:
        """The carts' view (3.9): per robot [x_P, vPx, y_P, vPy] (4N,)."""
        p = self.p_positions()
        v = self.commanded_velocity()
        return np.column_stack([p[:, 0], v[:, 0], p[:, 1], v[:, 1]]).reshape(-1)

    def _body_speeds(self, s_l: Any, s_r: Any) -> tuple[Any, Any]:
        ep = self.epuck
        wheel_l = ep.wheel_radius_mm * s_l / ep.steps_per_rad
        wheel_r = ep.wheel_radius_mm * s_r / ep.steps_per_rad
        return (wheel_r + wheel_l) / 2.0, (wheel_r - wheel_l) / ep.axle_mm

    # -- the firmware tick ---------------------------------------------------
    # The inner loop runs 100 times per simulated second per robot, so it works
    # on a plain list of floats with the math module: numpy's per-call
    # overhead on 2-vectors would dominate.
    def _tick(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """One firmware tick for every robot (state as an array)."""
        s = x.tolist()
        self._tick_list(s, u.tolist())
        return np.array(s)

    def _tick_list(self, s: list[float], u: list[float]) -> None:
        """One firmware loop (Appendix A, lines 99-138) for every robot, in
        place, after the virtual coupling (3.13) has updated the commanded
        velocities of P (semi-implicit Euler at the firmware rate)."""
        ep = self.epuck
        n = self.n_robots
        dt = ep.inner_loop_s
        eps = ep.eps_mm
        cos, sin, floor = math.cos, math.sin, math.floor
        if self.mode == "force":
            fx = [u[2 * i] for i in range(n)]
            fy = [u[2 * i + 1] for i in range(n)]
            px = [s[8 * i + X] + eps * cos(s[8 * i + TH]) for i in range(n)]
            py = [s[8 * i + Y] + eps * sin(s[8 * i + TH]) for i in range(n)]
            for a, b, k, h, l0 in self._springs:
                dx, dy = px[b] - px[a], py[b] - py[a]
                length = math.hypot(dx, dy)
                nx, ny = dx / length, dy / length
                dvx = s[8 * b + VPX] - s[8 * a + VPX]
                dvy = s[8 * b + VPY] - s[8 * a + VPY]
                f = k * (length - l0) + h * (nx * dvx + ny * dvy)  # (3.7), (3.13)
                fx[a] += f * nx
                fy[a] += f * ny
                fx[b] -= f * nx
                fy[b] -= f * ny
            for i in range(n):
                s[8 * i + VPX] += dt * fx[i] / self._masses[i]
                s[8 * i + VPY] += dt * fy[i] / self._masses[i]
        else:
            for i in range(n):
                s[8 * i + VPX] = u[2 * i]
                s[8 * i + VPY] = u[2 * i + 1]
        half_axle = ep.axle_mm / 2.0
        k_steps = ep.steps_per_rad / ep.wheel_radius_mm
        limit = ep.max_steps_s
        true_heading = self.heading == "true"
        for i in range(n):
            b = 8 * i
            if true_heading:
                s[b + TH_EST] = s[b + TH]
            th = s[b + TH_EST]
            c, sn = cos(th), sin(th)
            vpx, vpy = s[b + VPX], s[b + VPY]
            v = vpx * c + vpy * sn  # (2.3)
            w = (vpy * c - vpx * sn) / eps
            s[b + TH_EST] = th + dt * w  # line 108
            s_r = k_steps * (v + half_axle * w)  # lines 111-118
            s_l = k_steps * (v - half_axle * w)
            if ep.quantize:
                s_r, s_l = float(floor(s_r)), float(floor(s_l))
            if abs(s_r) > limit or abs(s_l) > limit:  # lines 120-123
                self.saturated_ticks += 1
                s_r = min(max(s_r, -limit), limit)
                s_l = min(max(s_l, -limit), limit)
            peak = max(abs(s_r), abs(s_l))
            if peak > self.max_abs_steps_s:
                self.max_abs_steps_s = peak
            s[b + SL], s[b + SR] = s_l, s_r
        self.ticks += 1

    def _move_list(self, s: list[float], dt: float) -> None:
        """Exact unicycle motion (2.1) for ``dt`` with constant wheel speeds, in place."""
        ep = self.epuck
        to_mm = ep.wheel_radius_mm / ep.steps_per_rad
        cos, sin = math.cos, math.sin
        for i in range(self.n_robots):
            b = 8 * i
            wheel_l, wheel_r = to_mm * s[b + SL], to_mm * s[b + SR]
            v = (wheel_r + wheel_l) / 2.0
            w = (wheel_r - wheel_l) / ep.axle_mm
            th = s[b + TH]
            turn = w * dt
            if abs(turn) < 1e-9:  # straight (the midpoint heading keeps O(turn^2))
                mid = th + 0.5 * turn
                s[b + X] += v * dt * cos(mid)
                s[b + Y] += v * dt * sin(mid)
            else:
                th1 = th + turn
                s[b + X] += v / w * (sin(th1) - sin(th))
                s[b + Y] -= v / w * (cos(th1) - cos(th))
            s[b + TH] = th + turn

    def _move(self, x: np.ndarray, dt: float) -> np.ndarray:
        s = x.tolist()
        self._move_list(s, dt)
        return np.array(s)

    def flow(self, t0: float, x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """Advance through the firmware ticks in (t0, t0 + dt]: exact arcs
        between ticks, a tick at every ``offset + k * inner_loop_s``."""
        period = self.epuck.inner_loop_s
        t_end = t0 + dt
        s = x0.tolist()
        ul = u.tolist()
        t = t0
        # index of the next tick strictly after t (a tick at t itself ran already)
        k = math.floor((t - self.tick_offset_s) / period + 1e-9) + 1
        while True:
            t_tick = self.tick_offset_s + k * period
            if t_tick > t_end + 1e-12:
                break
            self._move_list(s, t_tick - t)
            self._tick_list(s, ul)
            t = t_tick
            k += 1
        if t_end > t:
            self._move_list(s, t_end - t)
        return np.array(s)

    def velocity_output(self, robot: int):
        """Output map x -> commanded (virtual) velocity of P of ``robot``."""
        base = STATE_PER_ROBOT * robot

        def out(x: np.ndarray) -> np.ndarray:
            return np.array([x[base + VPX], x[base + VPY]])

        return out

    def disturbance_matrix(self) -> np.ndarray:
        """G (8N, 2N): how w (2 per robot, mm) shifts each robot's position."""
        G = np.zeros((self.n_states, 2 * self.n_robots))
        for i in range(self.n_robots):
            G[STATE_PER_ROBOT * i + X, 2 * i] = 1.0
            G[STATE_PER_ROBOT * i + Y, 2 * i + 1] = 1.0
        return G

    def p_output(self, robot: int):
        """Output map x -> P position of ``robot`` (for a sensor)."""
        eps = self.epuck.eps_mm
        base = STATE_PER_ROBOT * robot

        def out(x: np.ndarray) -> np.ndarray:
            th = x[base + TH]
            return np.array([x[base + X] + eps * math.cos(th), x[base + Y] + eps * math.sin(th)])

        return out
