"""The case study's parameters, with the thesis's values and this project's
choices for what the thesis leaves out (see ``shared/reference/case-study.md``).

Units throughout the case study (thesis 4.3): mm, mm/s, mN, kg, s. With F in mN
and m in kg, F/m is in mm/s^2; a spring constant in mN/mm is numerically N/m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import block_diag

from netsim import BoxCornerNoise, GaussianNoise

#: Sampling time of the controllers and of the disturbance w (3.1.1, 5.1).
TAU_S = 0.2
#: UWB position update rate (3.1.1).
UWB_RATE_HZ = 10.0
#: UWB measurement delay, Gaussian (3.1.1).
UWB_DELAY_MEAN_S = 0.2062
UWB_DELAY_STD_S = 0.0414
#: Bluetooth one-way delay (3.1.1), negligible but modelled on request.
BLUETOOTH_DELAY_MEAN_S = 0.01033
BLUETOOTH_DELAY_STD_S = 0.00611


@dataclass(frozen=True)
class SpringParams:
    """A virtual spring and damper (3.7); thesis leaves the values out.

    Attributes
    ----------
    k_el : float
        Spring constant, mN/mm (= N/m). Project default 0.1.
    h : float
        Damping, mN per mm/s (= N s/m). Project default 0.1.
    l0_mm : float
        Rest length, mm. Project default 500.
    """

    k_el: float = 0.1
    h: float = 0.1
    l0_mm: float = 500.0


@dataclass(frozen=True)
class NoiseParams:
    """Disturbances of the case study (3.1.2, 3.2).

    Attributes
    ----------
    Q : (2, 2) array
        Covariance of the process disturbance w, mm^2 per 0.2 s step (3.2).
    w_low, w_high : (2,) arrays
        Box W of w, mm (3.6).
    R : (2, 2) array
        Covariance of the UWB measurement noise v, mm^2 (3.1.2).
    v_low, v_high : (2,) arrays
        Box V of v, mm (3.3).
    corners : bool
        Stress runs: draw w and v at the corners of their boxes
        (:class:`netsim.BoxCornerNoise`) instead of the truncated Gaussians.
    corner_hold : int
        Draws each corner is held for (1: a new corner every draw).
    """

    Q: tuple = ((0.4205, -0.0015), (-0.0015, 0.4207))
    w_low: tuple = (-2.0, -2.0)
    w_high: tuple = (2.0, 2.0)
    R: tuple = ((845.0, 360.0), (360.0, 566.0))
    v_low: tuple = (-95.0, -75.0)
    v_high: tuple = (90.0, 80.0)
    match_moments: bool = True
    corners: bool = False
    corner_hold: int = 1

    def process_noise(self, n_robots: int = 1) -> GaussianNoise:
        """w for ``n_robots`` robots (independent), in its box W (3.6).

        With ``match_moments`` the truncated draws have covariance exactly Q
        (Q was measured on bounded disturbances); otherwise a Gaussian of
        covariance Q is truncated, which shrinks it by about 2 %.
        """
        if self.corners:
            return BoxCornerNoise(np.tile(self.w_low, n_robots), np.tile(self.w_high, n_robots),
                                  self.corner_hold)
        return GaussianNoise(
            block_diag(*[np.asarray(self.Q)] * n_robots),
            low=np.tile(self.w_low, n_robots),
            high=np.tile(self.w_high, n_robots),
            match_moments=self.match_moments,
        )

    def measurement_noise(self) -> GaussianNoise:
        """v of one UWB tag, in its box V (3.3), with covariance R (3.1.2)."""
        if self.corners:
            return BoxCornerNoise(self.v_low, self.v_high, self.corner_hold)
        return GaussianNoise(
            np.asarray(self.R), low=self.v_low, high=self.v_high, match_moments=self.match_moments
        )


@dataclass(frozen=True)
class EpuckParams:
    """The E-PUCK robot and its firmware (2.3, Appendix A).

    Attributes
    ----------
    wheel_radius_mm : float
        R = 20.5 mm (firmware ``R = 2.05f`` cm).
    axle_mm : float
        Distance between the wheels, 52 mm (firmware ``E = 5.2f`` cm).
    steps_per_rad : float
        500/pi steps per wheel radian (1000 steps per turn; firmware ``kk``).
    max_steps_s : float
        Wheel-speed saturation, 1000 steps/s.
    eps_mm : float
        Distance of point P ahead of the axle, 10 mm (firmware ``ecall = 1.0f`` cm).
    inner_loop_s : float
        Period of the firmware loop, 10 ms (firmware ``tau = 0.01f``).
    quantize : bool
        Truncate wheel speeds to whole steps/s with ``floor``, as the firmware does.
    """

    wheel_radius_mm: float = 20.5
    axle_mm: float = 52.0
    steps_per_rad: float = 500.0 / math.pi
    max_steps_s: float = 1000.0
    eps_mm: float = 10.0
    inner_loop_s: float = 0.01
    quantize: bool = True


#: The graph kinds of :class:`GraphSpec`.
GRAPH_KINDS = ("chain", "ring", "grid", "edges")


@dataclass(frozen=True)
class GraphSpec:
    """Which carts are joined by springs, and where they rest (thesis 3.3 has
    two carts and one spring; its future work asks for more).

    Attributes
    ----------
    kind : {"chain", "ring", "grid", "edges"}
        ``chain``: carts 1-2-...-M along 45 degrees (3.3), each a rest
        length l0 from the last; ``ring``: M >= 3 carts at the corners of a
        regular polygon of side l0, each joined to the next and the last to
        the first; ``grid``: ``rows`` rows of M / rows carts, l0 apart,
        each joined to its right and lower neighbour, numbered row by row;
        ``edges``: the springs ``edges`` between carts resting at
        ``positions``, each spring's rest length its length there.
    rows : int, optional
        The grid's rows (``grid`` only).
    edges : tuple of (int, int)
        0-based cart pairs (``edges`` only).
    positions : tuple of (x, y), optional
        Rest positions in mm (``edges``: required; the others compute theirs).
    """

    kind: str = "chain"
    rows: int | None = None
    edges: tuple[tuple[int, int], ...] = ()
    positions: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class CaseStudy:
    """All parameters of the case study, each with its documented default.

    Attributes
    ----------
    masses_kg : tuple of float
        Cart (robot) masses, one per agent; project default 0.2 kg each (4.3
        uses 200 g), two agents.
    spring : SpringParams
        Every spring's constant and damping, and (but for ``edges``) rest length.
    graph : GraphSpec
        Which carts the springs join (default: the thesis's chain).
    noise : NoiseParams
    epuck : EpuckParams
    tau_s : float
    """

    masses_kg: tuple[float, ...] = (0.2, 0.2)
    spring: SpringParams = field(default_factory=SpringParams)
    noise: NoiseParams = field(default_factory=NoiseParams)
    epuck: EpuckParams = field(default_factory=EpuckParams)
    tau_s: float = TAU_S
    graph: GraphSpec = field(default_factory=GraphSpec)

    @property
    def n_agents(self) -> int:
        return len(self.masses_kg)


#: The thesis's initial deviation of chapter 6: cart 2 displaced (240, -240) mm.
THESIS_X0_DEVIATION = np.array([0.0, 0.0, 0.0, 0.0, 240.0, 0.0, -240.0, 0.0])
#: Initial P deviations of the robust runs on the replica (6.4's start, mm):
#: robot 2 displaced (120, -120) mm (docs/robust-design.md).
ROBUST_START = np.array([[0.0, 0.0], [120.0, -120.0]])
#: Initial headings of 7.1 (rad): the robots face each other at pi/2 and 0.
THESIS_THETA0_RAD = (math.pi / 2, 0.0)
