"""The joint error system of output-feedback tube DPC and its invariant sets.

Each agent i applies u_i = uhat_i + K_i (xbar_i - xhat_i) (5.7), where xhat_i is
its nominal state (never reset to the measurement: xhat(k|k) = xhat(k|k-1))
and xbar_i its estimate: the known velocities (5.1) and an estimate of the
positions that a fixed-gain observer corrects with the delayed measurement,
predicted to now with the known motion (L = 1 is the predictor (5.2)). With

- s = x - xhat, every agent's true-state error (stacked),
- e = P'x - phat, every agent's position-estimation error (P of (5.3)),

the true dynamics (5.4) and the nominal model (4.2) give

    s+ = (A + B K) s - B K P e + A_off delta + P w
    e+ = (1 - L)(e + w) + L (r - v) + o

where A is the coupled model, K = diag(K_i), A_off its coupling blocks
(x_j - xtilde_j = s_j + delta_j, delta_j = xhat_j - xtilde_j in E_j, the
deviation from the references the agents exchanged), w the process
disturbance on the positions (3.6), v the measurement noise (3.3) and r the
displacement the prediction of a measurement to now misses: the w of the
steps since its sample time (at most ``age_steps`` of them, once measurements
older than the age bound are dropped), and o the error of the known
displacements (the integrals of the known velocities, on both branches). So
xi = (s, e) follows

    xi+ = Phi xi + G d,   Phi = [[A + B K, -B K P], [0, (1 - L) I]],

with d = (w, v, delta, r, o) free in a box at every step: nothing lets the noise
repeat as (5.8) does, and the minimal robust positively invariant set of this
system (Rakovic, Kerrigan, Kouramas and Mayne 2005) is an honest tube. It is
the zonotope sum_k Phi^k G D, used only through its support function

    h(c) = sum_k h_D(G' Phi'^k c),

with a rigorous bound on the tail of the series, so every tightening below is
an outer bound (Mayne, Seron and Rakovic 2005 for the tube; Mayne, Rakovic,
Findeisen and Allgower 2006 for its output-feedback form; Farina and
Scattolini 2012 for the distributed references and E).

The run starts with xhat(0) = x(0) (Algorithm 4.1's known start) and the
estimate from the first measurement, so xi(0) = (0, e(0)) with e(0) in
-V + R: :meth:`ErrorSystem.sup_support` bounds h over every reachable set
Xi_t = Phi^t Xi_0 + sum_{j<t} Phi^j G D, t >= 0, which is the start-up margin.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netsim import ConfigurationError

#: Terms of the series computed exactly before the tail is bounded.
DEFAULT_TERMS = 3000


@dataclass(frozen=True)
class NoiseBoxes:
    """The boxes the error system's disturbances are free in, per agent
    (positions only: mm, mm per step).

    Attributes
    ----------
    w_low, w_high : (p,) arrays
        Process disturbance on the positions at every step (3.6).
    v_low, v_high : (p,) arrays
        Measurement noise (3.3).
    age_steps : int
        The w of at most this many steps lie between a measurement's sample
        and the control instant it is used at (measurements older are dropped).
    odometry_mm : (p,) array
        Bound on o, the error of the known displacements in one estimate
        update (see the module docstring).
    first_odometry_mm : (p,) array
        The same for the first estimate (a measurement predicted to now over
        its whole age); default ``odometry_mm``.
    """

    w_low: np.ndarray
    w_high: np.ndarray
    v_low: np.ndarray
    v_high: np.ndarray
    age_steps: int = 2
    odometry_mm: np.ndarray | None = None
    first_odometry_mm: np.ndarray | None = None

    def __post_init__(self) -> None:
        for lo, hi, what in ((self.w_low, self.w_high, "w"), (self.v_low, self.v_high, "v")):
            if np.any(np.asarray(lo) > np.asarray(hi)) or not np.all(np.isfinite(lo)) \
                    or not np.all(np.isfinite(hi)):
                raise ConfigurationError(f"the {what} box needs finite low <= high")
        if self.age_steps < 0:
            raise ConfigurationError(f"age_steps must be >= 0, got {self.age_steps}")

    def r_box(self) -> tuple[np.ndarray, np.ndarray]:
        """The box of r: the w of ``age_steps`` steps."""
        n = self.age_steps
        return n * np.asarray(self.w_low, float), n * np.asarray(self.w_high, float)

    def o_half(self, first: bool = False) -> np.ndarray:
        """Half-widths of the box of o (of the first estimate's, if ``first``)."""
        value = self.first_odometry_mm if first and self.first_odometry_mm is not None \
            else self.odometry_mm
        return np.zeros(np.asarray(self.w_low).shape) if value is None \
            else np.abs(np.asarray(value, float))


class ErrorSystem:
    """xi+ = Phi xi + G d, d in the box [lo, hi], for M agents.

    Parameters
    ----------
    A, B : arrays
        The coupled model (n, n), (n, m), agents' blocks on the diagonal.
    K : array (m, n)
        Block-diagonal feedback of every agent.
    P : array (n, p)
        Selection of the positions (p of them) from the state.
    L : float
        The observer's gain, 0 < L <= 1 (1: the predictor (5.2)).
    state_sizes : sequence of int
        Agents' state sizes (to zero the diagonal blocks of A_off).
    noise : NoiseBoxes
        Per-agent boxes (tiled over the agents).
    E_half : (n,) array
        Half-widths of the box E of xhat - xtilde, stacked over agents.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, K: np.ndarray, P: np.ndarray, L: float,
                 state_sizes: list[int], noise: NoiseBoxes, E_half: np.ndarray) -> None:
        if not 0 < L <= 1:
            raise ConfigurationError(f"the observer gain L must be in (0, 1], got {L}")
        n, m = B.shape
        p = P.shape[1]
        M = len(state_sizes)
        self.n, self.m, self.p, self.L = n, m, p, float(L)
        A_off = A.copy()
        offs = np.cumsum([0, *state_sizes])
        for i in range(M):
            A_off[offs[i]:offs[i + 1], offs[i]:offs[i + 1]] = 0.0
        self.Phi = np.zeros((n + p, n + p))
        self.Phi[:n, :n] = A + B @ K
        self.Phi[:n, n:] = -B @ K @ P
        self.Phi[n:, n:] = (1.0 - L) * np.eye(p)
        Gw = np.vstack([P, (1.0 - L) * np.eye(p)])
        Gv = np.vstack([np.zeros((n, p)), -L * np.eye(p)])
        Gd = np.vstack([A_off, np.zeros((p, n))])
        Gr = np.vstack([np.zeros((n, p)), L * np.eye(p)])
        Go = np.vstack([np.zeros((n, p)), np.eye(p)])
        self.G = np.hstack([Gw, Gv, Gd, Gr, Go])
        tile = M if p % M == 0 else 1
        r_lo, r_hi = noise.r_box()
        E_half = np.asarray(E_half, float)
        o = np.tile(noise.o_half(), tile)
        self.lo = np.concatenate([np.tile(noise.w_low, tile), np.tile(noise.v_low, tile),
                                  -E_half, np.tile(r_lo, tile), -o]).astype(float)
        self.hi = np.concatenate([np.tile(noise.w_high, tile), np.tile(noise.v_high, tile),
                                  E_half, np.tile(r_hi, tile), o]).astype(float)
        if self.G.shape[1] != self.lo.size:
            raise ConfigurationError(f"disturbance sizes do not fit: G has {self.G.shape[1]} "
                                     f"columns, the boxes {self.lo.size} entries")
        # the start: s(0) = 0, e(0) = r - v + o (the first estimate is a
        # measurement predicted to now)
        self.G0 = np.vstack([np.zeros((n, p)), np.eye(p)])
        o0 = np.tile(noise.o_half(first=True), tile)
        self.lo0 = np.tile(-noise.v_high, tile) + np.tile(r_lo, tile) - o0
        self.hi0 = np.tile(-noise.v_low, tile) + np.tile(r_hi, tile) + o0
        self.rho = float(np.max(np.abs(np.linalg.eigvals(self.Phi))))

    @property
    def dim(self) -> int:
        return self.n + self.p

    @staticmethod
    def _box_support(G: np.ndarray, lo: np.ndarray, hi: np.ndarray, C: np.ndarray) -> np.ndarray:
        """h of the set G [lo, hi] in the directions C (columns)."""
        GC = G.T @ C
        return GC.T @ ((lo + hi) / 2) + np.abs(GC).T @ ((hi - lo) / 2)

    def _tail_factor(self, terms: int) -> float:
        """A bound on sum_{k >= terms} ||Phi^k||_2."""
        if self.rho >= 1.0:
            return np.inf
        # a power m with ||Phi^m|| < 1, then geometric blocks of m terms
        powers = [np.eye(self.dim)]
        for _ in range(4000):
            powers.append(self.Phi @ powers[-1])
            if np.linalg.norm(powers[-1], 2) < 0.5:
                break
        m = len(powers) - 1
        q = float(np.linalg.norm(powers[-1], 2))
        if q >= 1.0:
            return np.inf
        block = sum(float(np.linalg.norm(Pk, 2)) for Pk in powers[:m])
        Ps = np.linalg.matrix_power(self.Phi, terms)
        return float(np.linalg.norm(Ps, 2)) * block / (1.0 - q)

    def sup_support(self, C: np.ndarray, terms: int = DEFAULT_TERMS
                    ) -> tuple[np.ndarray, np.ndarray]:
        """(minimal RPI support, sup over t of the reachable sets' support)
        in the directions ``C`` (columns), both outer bounds: the series is
        summed for ``terms`` terms and its tail bounded by norms."""
        C = np.atleast_2d(np.asarray(C, float))
        if C.shape[0] != self.dim:
            C = C.T
        tail = self._tail_factor(terms)
        rG = np.linalg.norm((self.hi - self.lo) / 2) + np.linalg.norm((self.hi + self.lo) / 2)
        r0 = np.linalg.norm((self.hi0 - self.lo0) / 2) + np.linalg.norm((self.hi0 + self.lo0) / 2)
        gnorm = float(np.linalg.norm(self.G, 2))
        cnorm = np.linalg.norm(C, axis=0)
        D = C.copy()
        partial = np.zeros(C.shape[1])
        best = np.full(C.shape[1], -np.inf)
        for _ in range(terms):
            h0 = self._box_support(self.G0, self.lo0, self.hi0, D)
            best = np.maximum(best, h0 + partial)
            partial = partial + self._box_support(self.G, self.lo, self.hi, D)
            D = self.Phi.T @ D
        tail_D = tail * gnorm * rG * cnorm        # |sum_{k >= terms} h_D(...)|
        tail_0 = tail * r0 * cnorm                # |h_0(Phi'^t c)|, t >= terms
        mrpi = partial + tail_D
        sup = np.maximum(best, partial + tail_D + tail_0)
        return mrpi, sup

    def directions(self, rows: np.ndarray) -> np.ndarray:
        """Directions (columns) +-rows, for upper and lower extents."""
        rows = np.atleast_2d(rows)
        return np.vstack([rows, -rows]).T
