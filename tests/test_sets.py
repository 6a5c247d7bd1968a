"""Sets by support functions, Rakovic's minimal-RPI approximation, template
RPI polytopes, Pontryagin differences."""

import numpy as np
import pytest

from dpc.mpc import sets, tubes


def test_zonotope_support_matches_brute_force_over_vertices():
    rng = np.random.default_rng(0)
    for n, m in ((2, 5), (3, 7), (4, 9)):
        Z = sets.Zonotope(rng.normal(size=n), rng.normal(size=(n, m)))
        V = Z.vertices_brute_force()
        D = rng.normal(size=(50, n))
        assert np.allclose(Z.support(D), (D @ V.T).max(axis=1), atol=1e-12)
        # linear maps and sums stay exact
        M = rng.normal(size=(2, n))
        assert np.allclose(Z.linear_map(M).support(D[:, :2]), (D[:, :2] @ (V @ M.T).T).max(axis=1))
        S = Z + Z.linear_map(np.eye(n) * 0.5)  # = 1.5 Z for a convex set
        assert np.allclose(S.support(D), 1.5 * (D @ V.T).max(axis=1), atol=1e-9)


def test_box_and_hpolytope_supports_agree():
    box = sets.Box([-1.0, -2.0, 0.5], [3.0, 1.0, 2.0])
    poly = box.as_hpolytope()
    rng = np.random.default_rng(1)
    D = rng.normal(size=(30, 3))
    assert np.allclose(box.support(D), poly.support(D), atol=1e-9)
    assert np.allclose(box.support(D), box.as_zonotope().support(D), atol=1e-12)


def test_pontryagin_differences_are_exact():
    square = sets.Box.symmetric([2.0, 2.0]).as_hpolytope()
    diamond = sets.Zonotope(np.zeros(2), np.array([[0.5, 0.5], [0.5, -0.5]]))  # |x|+|y| <= 1
    diff = square.minus(diamond)
    assert np.allclose(diff.b, [1.0, 1.0, 1.0, 1.0])  # [-1, 1]^2
    assert sets.Box([-3, -1], [3, 1]).minus(sets.Box([-1, -0.5], [2, 0.5])).lower.tolist() == [
        -2,
        -0.5,
    ]
    # (P - S) + S lies in P, and touches every facet of P
    rng = np.random.default_rng(2)
    P = sets.HPolytope(rng.normal(size=(12, 3)), np.ones(12) * 3 + rng.random(12))
    S = sets.Zonotope(np.zeros(3), 0.2 * rng.normal(size=(3, 4)))
    back = np.asarray(P.minus(S).support(P.A)) + np.asarray(S.support(P.A))
    assert np.all(back <= P.b + 1e-8)
    tight = np.isclose(back, P.b, atol=1e-6)
    assert tight.sum() >= 3  # the non-redundant facets are reached exactly


def test_emptiness_reports_by_how_much():
    empty = sets.HPolytope(np.array([[1.0], [-1.0]]), np.array([-1.0, -1.0]))  # x <= -1, x >= 1
    centre, radius = empty.chebyshev()
    assert radius == pytest.approx(-1.0)
    assert empty.is_empty
    assert sets.Box([1.0, 0.0], [0.0, 1.0]).emptiness == pytest.approx(1.0)


@pytest.fixture(scope="module")
def rpi_case():
    F = np.array([[0.9, 0.25], [-0.2, 0.85]])
    W = sets.Box.symmetric([1.0, 0.5])
    return F, W, tubes.minimal_rpi(F, W, alpha=0.01)


def test_minimal_rpi_s_alpha_and_epsilon(rpi_case):
    F, W, res = rpi_case
    normals = sets.zonotope_facet_normals(W.as_zonotope())
    hW = W.support(normals)
    Fs = np.linalg.matrix_power(F, res.s)
    Fs1 = np.linalg.matrix_power(F, res.s - 1)
    assert np.all(W.support(normals @ Fs) <= 0.01 * hW)  # F^s W in alpha W
    assert not np.all(W.support(normals @ Fs1) <= 0.01 * hW)  # s is the smallest
    # Z lies within epsilon (inf-norm) of the minimal RPI set (a long partial sum
    # is a lower bound of it): h_Z(d) <= h_Finf(d) + eps |d|_1
    rng = np.random.default_rng(3)
    D = rng.normal(size=(500, 2))
    series = sum(np.asarray(W.support(D @ np.linalg.matrix_power(F, k))) for k in range(600))
    assert np.all(res.Z.support(D) <= series + res.epsilon * np.abs(D).sum(axis=1) + 1e-9)
    assert np.all(res.Z.support(D) >= series - 1e-9)  # and it is an outer bound
    print(f"\nmRPI: s = {res.s}, epsilon = {res.epsilon:.4f}")


def test_minimal_rpi_is_rpi_in_template_and_random_directions(rpi_case):
    F, W, res = rpi_case
    template = np.vstack([sets.box_directions(2) @ np.linalg.matrix_power(F, k) for k in range(6)])
    assert tubes.rpi_violation(res.Z, F, W, template) <= 1e-9
    rng = np.random.default_rng(4)
    assert tubes.rpi_violation(res.Z, F, W, rng.normal(size=(500, 2))) <= 1e-9


def test_template_polytope_is_proven_rpi_and_contains_Z(rpi_case):
    F, W, res = rpi_case
    T = np.vstack([sets.box_directions(2) @ np.linalg.matrix_power(F, k) for k in range(4)])
    P = tubes.rpi_template(res.Z, F, W, T)
    assert tubes.rpi_violation_exact(P, F, W) <= 1e-9
    assert res.Z.is_subset_of(P, tol=1e-9)
    rng = np.random.default_rng(5)
    assert tubes.rpi_violation(P, F, W, rng.normal(size=(200, 2))) <= 1e-7
    # an outer box of Z is not RPI in general (finding of case-study.md)
    box = sets.box_hull(res.Z).as_hpolytope()
    assert tubes.rpi_violation_exact(box, F, W) > 0


def test_axis_extents_and_polygons_are_kept_on_the_set_and_handed_out_as_copies(monkeypatch):
    """A set's axis extents and projection polygons are computed once (the
    report, the arena and the view's panels ask for them at every run) and
    each caller gets its own copy: the second ask makes no support LP, and
    writing into an answer changes no later one. The answers are the
    polytope's: a square's extents are its half-widths, its polygon in its
    own facet directions its four corners."""
    square = sets.HPolytope(np.vstack([np.eye(2), -np.eye(2)]), np.array([1.0, 2.0, 1.0, 2.0]))
    calls = []
    support = sets.HPolytope.support
    monkeypatch.setattr(sets.HPolytope, "support",
                        lambda self, d: calls.append(np.shape(d)) or support(self, d))
    first = square.axis_extents()
    assert np.array_equal(first, [[-1.0, -2.0], [1.0, 2.0]])
    first[:] = 99.0
    assert np.array_equal(square.axis_extents(), [[-1.0, -2.0], [1.0, 2.0]])
    corners = square.projection_polygon(0, 1, 4)
    assert np.allclose(corners, [[1, 2], [-1, 2], [-1, -2], [1, -2]], atol=1e-12)
    corners[:] = 0.0
    assert np.allclose(square.projection_polygon(0, 1, 4), [[1, 2], [-1, 2], [-1, -2], [1, -2]],
                       atol=1e-12)
    assert len(square.projection_polygon(0, 1, 8)) == 8       # another question: asked
    assert calls == [(2, 2), (2, 2), (4, 2), (8, 2)]
