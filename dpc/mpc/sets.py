"""Convex sets by support functions: boxes, zonotopes, H-polytopes (the
invariant sets built from them are :mod:`dpc.mpc.tubes`).

Every set answers ``support(d)``, h(d) = max_{x in S} d.x, for a direction or
a batch of directions. Linear maps and Minkowski sums stay exact (zonotopes
map and add in closed form; other sums are kept lazily); a Pontryagin
difference of an H-polytope by any set is exact by support functions:
{x : A x <= b} - S = {x : A x <= b - h_S(A)}. Containment of any set in an
H-polytope is exact the same way. No H-representation of a large zonotope is
ever built.

Why this module is long: it is one concept, the sets and the operations
between them (sums, maps, differences, containment, facets); split by kind
of set, each part would need the others for its operations.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Sequence

import highspy
import numpy as np
from scipy import sparse
from scipy.linalg import block_diag
from scipy.optimize import linprog

from netsim import ConfigurationError, NetsimError


class SetError(NetsimError, RuntimeError):
    """A set computation failed: an LP did not solve, no RPI set was found
    within the iteration limit. Wrong arguments raise
    :class:`~netsim.errors.ConfigurationError` instead."""


class _PolytopeLP:
    """max d.x over {x : A x <= b} for many d, on one HiGHS model whose cost
    (or one row's bound) changes between solves, each warm-started from the
    last basis: the same simplex optimum as one ``linprog`` per direction,
    without rebuilding the problem (about 8x faster on the design's small
    polytopes)."""

    def __init__(self, A: np.ndarray, b: np.ndarray) -> None:
        m, n = A.shape
        inf = highspy.kHighsInf
        self.n = n
        self.h = highspy.Highs()
        self.h.setOptionValue("output_flag", False)
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = n, m
        lp.col_cost_ = np.zeros(n)
        lp.col_lower_, lp.col_upper_ = np.full(n, -inf), np.full(n, inf)
        lp.row_lower_, lp.row_upper_ = np.full(m, -inf), np.asarray(b, float).copy()
        A_csc = sparse.csc_matrix(A)
        lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
        lp.a_matrix_.start_, lp.a_matrix_.index_ = A_csc.indptr, A_csc.indices
        lp.a_matrix_.value_ = A_csc.data
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = n, m
        lp.sense_ = highspy.ObjSense.kMaximize
        self.h.passModel(lp)
        self._cols = np.arange(n, dtype=np.int32)

    def maximise(self, d: np.ndarray) -> float:
        """max d.x (-inf if empty, inf if unbounded); raises :class:`SetError`
        if HiGHS stops for another reason."""
        h, status = self.h, highspy.HighsModelStatus
        h.changeColsCost(self.n, self._cols, np.asarray(d, float))
        h.run()
        st = h.getModelStatus()
        if st == status.kOptimal:
            return float(h.getInfo().objective_function_value)
        if st == status.kInfeasible:
            return -np.inf
        if st in (status.kUnbounded, status.kUnboundedOrInfeasible):
            return np.inf
        raise SetError(f"support LP failed: {h.modelStatusToString(st)}")

    def set_row_bound(self, r: int, upper: float) -> None:
        self.h.changeRowBounds(r, -highspy.kHighsInf, upper)


class ConvexSet(ABC):
    """Contract: ``dim`` and ``support(d)`` for d of shape (n,) or (m, n)."""

    dim: int

    @abstractmethod
    def support(self, d: np.ndarray) -> np.ndarray | float:
        """h(d) = max over the set of d . x (a float, or one value per row)."""

    # -- combinators --------------------------------------------------------
    def linear_map(self, M: np.ndarray) -> "ConvexSet":
        """{M x : x in S}."""
        return MappedSet(np.atleast_2d(np.asarray(M, float)), self)

    def __add__(self, other: "ConvexSet") -> "ConvexSet":
        """Minkowski sum."""
        return SumSet((self, other))

    def scaled(self, factor: float) -> "ConvexSet":
        return self.linear_map(factor * np.eye(self.dim))

    def axis_extents(self) -> np.ndarray:
        """(lower, upper) support along each axis, shape (2, n): [-h(-e_i), h(e_i)].

        Kept on the set (a copy returned), as :meth:`projection_polygon`'s
        answers are: a set never changes, and the report, the arena and the
        view's panels ask for the same ones at every run of a design (2 n
        support LPs each on a polytope)."""
        memo = self._memo()
        out = memo.get("axis_extents")
        if out is None:
            eye = np.eye(self.dim)
            out = memo["axis_extents"] = np.vstack([-np.asarray(self.support(-eye)),
                                                    np.asarray(self.support(eye))])
        return out.copy()

    def _memo(self) -> dict:
        """This set's kept answers (in the frozen dataclass's own dict)."""
        return self.__dict__.setdefault("_answers", {})

    def projection_polygon(self, i: int, j: int, n_directions: int = 64) -> np.ndarray:
        """Outer polygon of the projection on axes (i, j): the intersection of
        the supporting half-planes in ``n_directions`` evenly spaced directions,
        as its vertices (n_directions, 2), counter-clockwise. Exact for a
        polytope whose facet normals are among the directions; otherwise
        within a factor 1/cos(pi/n_directions) of the projection. (Kept on
        the set: :meth:`axis_extents`.)"""
        memo = self._memo()
        kept = memo.get(("projection_polygon", i, j, n_directions))
        if kept is not None:
            return kept.copy()
        theta = 2 * np.pi * np.arange(n_directions) / n_directions
        d2 = np.column_stack([np.cos(theta), np.sin(theta)])
        d = np.zeros((n_directions, self.dim))
        d[:, i], d[:, j] = d2[:, 0], d2[:, 1]
        h = np.asarray(self.support(d), float)
        # vertex k: the corner of half-planes k and k+1
        nxt = np.roll(np.arange(n_directions), -1)
        out = np.empty((n_directions, 2))
        for k, m in enumerate(nxt):
            out[k] = np.linalg.solve(np.vstack([d2[k], d2[m]]), [h[k], h[m]])
        memo[("projection_polygon", i, j, n_directions)] = out
        return out.copy()

    def is_subset_of(self, poly: "HPolytope", tol: float = 1e-9) -> bool:
        """Exact test S subset of {A x <= b} by support functions."""
        return bool(np.all(np.asarray(self.support(poly.A)) <= poly.b + tol))

    def subset_margin(self, poly: "HPolytope") -> float:
        """min_r (b_r - h_S(a_r)) / |a_r|: positive means strictly inside."""
        gap = poly.b - np.asarray(self.support(poly.A))
        return float(np.min(gap / np.linalg.norm(poly.A, axis=1)))


@dataclass(frozen=True, eq=False)
class Zonotope(ConvexSet):
    """{c + G xi : |xi|_inf <= 1}; the support function is closed form:
    h(d) = d.c + sum_k |d.g_k|."""

    center: np.ndarray
    generators: np.ndarray

    def __post_init__(self) -> None:
        c = np.asarray(self.center, float).reshape(-1)
        G = np.asarray(self.generators, float).reshape(c.size, -1)
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "generators", G)
        object.__setattr__(self, "dim", c.size)

    def support(self, d: np.ndarray) -> np.ndarray | float:
        d = np.asarray(d, float)
        return d @ self.center + np.abs(d @ self.generators).sum(axis=-1)

    def linear_map(self, M: np.ndarray) -> "Zonotope":
        M = np.atleast_2d(np.asarray(M, float))
        return Zonotope(M @ self.center, M @ self.generators)

    def __add__(self, other: ConvexSet) -> ConvexSet:
        if isinstance(other, Zonotope):
            return Zonotope(
                self.center + other.center, np.hstack([self.generators, other.generators])
            )
        if isinstance(other, Box):
            return self + other.as_zonotope()
        return SumSet((self, other))

    def scaled(self, factor: float) -> "Zonotope":
        return Zonotope(factor * self.center, factor * self.generators)

    def vertices_brute_force(self) -> np.ndarray:
        """All 2^m sign combinations (for tests on small zonotopes only)."""
        m = self.generators.shape[1]
        if m > 16:
            raise ConfigurationError("too many generators for brute force")
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * m)).reshape(m, -1).T
        return self.center + signs @ self.generators.T


@dataclass(frozen=True, eq=False)
class Box(ConvexSet):
    """{x : lower <= x <= upper} (a hyperrectangle)."""

    lower: np.ndarray
    upper: np.ndarray

    def __post_init__(self) -> None:
        lo = np.asarray(self.lower, float).reshape(-1)
        hi = np.asarray(self.upper, float).reshape(-1)
        if lo.shape != hi.shape:
            raise ConfigurationError("box bounds must have the same length")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "dim", lo.size)

    @classmethod
    def symmetric(cls, half_widths: Sequence[float]) -> "Box":
        h = np.asarray(half_widths, float)
        return cls(-h, h)

    @property
    def is_empty(self) -> bool:
        return bool(np.any(self.lower > self.upper))

    @property
    def emptiness(self) -> float:
        """How far from non-empty: max_i (lower_i - upper_i), <= 0 if non-empty."""
        return float(np.max(self.lower - self.upper))

    def support(self, d: np.ndarray) -> np.ndarray | float:
        d = np.asarray(d, float)
        return np.maximum(d * self.lower, d * self.upper).sum(axis=-1)

    def as_zonotope(self) -> Zonotope:
        return Zonotope((self.lower + self.upper) / 2, np.diag((self.upper - self.lower) / 2))

    def as_hpolytope(self) -> "HPolytope":
        eye = np.eye(self.dim)
        return HPolytope(np.vstack([eye, -eye]), np.concatenate([self.upper, -self.lower]))

    def linear_map(self, M: np.ndarray) -> Zonotope:
        return self.as_zonotope().linear_map(M)

    def __add__(self, other: ConvexSet) -> ConvexSet:
        if isinstance(other, Box):
            return Box(self.lower + other.lower, self.upper + other.upper)
        return self.as_zonotope() + other

    def minus(self, other: ConvexSet) -> "Box":
        """Pontryagin difference self - other, exact: a box again."""
        lo, hi = other.axis_extents()
        return Box(self.lower - lo, self.upper - hi)

    def contains(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(x >= self.lower - tol) and np.all(x <= self.upper + tol))


@dataclass(frozen=True, eq=False)
class HPolytope(ConvexSet):
    """{x : A x <= b}; support by linear programming (HiGHS)."""

    A: np.ndarray
    b: np.ndarray

    def __post_init__(self) -> None:
        A = np.atleast_2d(np.asarray(self.A, float))
        b = np.asarray(self.b, float).reshape(-1)
        if A.shape[0] != b.size:
            raise ConfigurationError(f"H-polytope: {A.shape[0]} rows but {b.size} bounds")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "dim", A.shape[1])

    def support(self, d: np.ndarray) -> np.ndarray | float:
        d = np.asarray(d, float)
        if d.ndim == 2:
            lp = _PolytopeLP(self.A, self.b)
            return np.array([lp.maximise(row) for row in d])
        res = linprog(
            -d, A_ub=self.A, b_ub=self.b, bounds=[(None, None)] * self.dim, method="highs"
        )
        if res.status == 2:
            return -np.inf
        if res.status == 3:
            return np.inf
        if res.status != 0:
            raise SetError(f"support LP failed: {res.message}")
        return float(-res.fun)

    def minus(self, other: ConvexSet) -> "HPolytope":
        """Pontryagin difference, exact: {x : A x <= b - h_other(A)}."""
        return HPolytope(self.A, self.b - np.asarray(other.support(self.A)))

    def contains(self, x: np.ndarray, tol: float = 1e-9) -> bool:
        return bool(np.all(self.A @ x <= self.b + tol))

    def chebyshev(self) -> tuple[np.ndarray, float]:
        """Centre and radius of the largest inscribed ball; a negative radius
        means the polytope is empty, by that much (distance units)."""
        norms = np.linalg.norm(self.A, axis=1)
        c = np.zeros(self.dim + 1)
        c[-1] = -1.0
        A = np.hstack([self.A, norms[:, None]])
        res = linprog(
            c, A_ub=A, b_ub=self.b, bounds=[(None, None)] * self.dim + [(None, 1e9)], method="highs"
        )
        if res.status != 0:
            raise SetError(f"Chebyshev LP failed: {res.message}")
        return res.x[:-1], float(res.x[-1])

    @property
    def is_empty(self) -> bool:
        return self.chebyshev()[1] < 0

    def without_redundant_rows(self, tol: float = 1e-9) -> "HPolytope":
        """The same polytope with redundant inequalities removed (one LP per
        row: a row is redundant if the others already bound it)."""
        keep = np.ones(len(self.b), bool)
        lp = _PolytopeLP(self.A, self.b)
        for r in range(len(self.b)):
            keep[r] = False
            lp.set_row_bound(r, highspy.kHighsInf)
            try:
                best = lp.maximise(self.A[r])
            except SetError:
                best = np.inf
            if not np.isfinite(best) or best > self.b[r] + tol * max(1.0, abs(self.b[r])):
                keep[r] = True
                lp.set_row_bound(r, float(self.b[r]))
        return HPolytope(self.A[keep], self.b[keep])

    def scaled(self, factor: float) -> "HPolytope":
        if factor <= 0:
            raise ConfigurationError("scale factor must be positive")
        return HPolytope(self.A, factor * self.b)


@dataclass(frozen=True, eq=False)
class MappedSet(ConvexSet):
    """{M x : x in S}, lazily: h(d) = h_S(M^T d)."""

    M: np.ndarray
    inner: ConvexSet

    def __post_init__(self) -> None:
        object.__setattr__(self, "dim", self.M.shape[0])

    def support(self, d: np.ndarray) -> np.ndarray | float:
        return self.inner.support(np.asarray(d, float) @ self.M)


@dataclass(frozen=True, eq=False)
class SumSet(ConvexSet):
    """Minkowski sum of sets, lazily: h = sum of supports."""

    parts: tuple[ConvexSet, ...]

    def __post_init__(self) -> None:
        dims = {p.dim for p in self.parts}
        if len(dims) != 1:
            raise ConfigurationError(f"Minkowski sum of sets of dimensions {sorted(dims)}")
        object.__setattr__(self, "dim", dims.pop())

    def support(self, d: np.ndarray) -> np.ndarray | float:
        return sum(np.asarray(p.support(d)) for p in self.parts)


def box_hull(s: ConvexSet) -> Box:
    """The smallest box containing ``s`` (the thesis's choice for W_i, 4.6)."""
    lo, hi = s.axis_extents()
    return Box(lo, hi)


def block_diagonal(polys: Sequence[HPolytope]) -> tuple[np.ndarray, np.ndarray]:
    """(A, b) of the Cartesian product of H-polytopes (the agents' sets stacked)."""
    return block_diag(*[p.A for p in polys]), np.concatenate([p.b for p in polys])


#: Generators shorter than this are taken as zero by the facet enumeration
#: (:func:`zonotope_facet_normals`) and so by every tube computation built on it.
GENERATOR_TOL = 1e-10


def resolved_generators(Z: Zonotope, tol: float = GENERATOR_TOL) -> np.ndarray:
    """``Z``'s generators longer than ``tol``: the ones the facet enumeration
    sees (a zonotope whose generators are all shorter is a point to it)."""
    return Z.generators[:, np.linalg.norm(Z.generators, axis=0) > tol]


def zonotope_facet_normals(Z: Zonotope, tol: float = GENERATOR_TOL) -> np.ndarray:
    """Facet normals of a full-dimensional zonotope (both signs): normals to
    every (n-1)-subset of generators that spans a hyperplane. Only for small
    zonotopes (a box, a sum of a few boxes)."""
    from itertools import combinations

    G = resolved_generators(Z, tol)
    n, m = G.shape
    if n == 1:
        return np.array([[1.0], [-1.0]])
    rank = int(np.linalg.matrix_rank(G)) if m else 0
    if rank < n:
        raise ConfigurationError(f"the zonotope is flat: its generators span {rank} of its "
                                 f"{n} dimensions")
    normals = []
    for idx in combinations(range(m), n - 1):
        sub = G[:, idx]
        # null space of sub^T: the normal of the hyperplane spanned by sub
        u, sv, vt = np.linalg.svd(sub.T)
        if sv.size and sv[-1] < tol * max(1.0, sv[0]) and sub.shape[1] == n - 1:
            continue
        nvec = vt[-1]
        if np.linalg.norm(sub.T @ nvec) > 1e-8:
            continue
        nvec = nvec / np.linalg.norm(nvec)
        normals.append(nvec)
    N = np.array(normals)
    # de-duplicate up to sign
    keep: list[np.ndarray] = []
    for v in N:
        if not any(abs(abs(v @ k) - 1.0) < 1e-9 for k in keep):
            keep.append(v)
    K = np.array(keep)
    return np.vstack([K, -K])


def box_directions(n: int) -> np.ndarray:
    """+-e_i: the directions of a box template."""
    eye = np.eye(n)
    return np.vstack([eye, -eye])
