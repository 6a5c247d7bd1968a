"""Spring-coupled carts: linearisation (3.8)-(3.10), ME-ZOH (3.11), nonlinear
vs linear model."""
import math

import numpy as np
import pytest

import netsim as ns
from dpc.casestudy import carts
from dpc.casestudy.params import THESIS_X0_DEVIATION, CaseStudy, SpringParams
from dpc.mpc import discretization
from dpc.mpc.model import partition


def fd_jacobian(graph, x, u, h=1e-4):
    n = x.size
    J = np.zeros((n, n))
    for k in range(n):
        e = np.zeros(n)
        e[k] = h
        J[:, k] = (carts.derivative(graph, x + e, u) - carts.derivative(graph, x - e, u)) / (2 * h)
    Ju = np.zeros((n, u.size))
    for k in range(u.size):
        e = np.zeros(u.size)
        e[k] = h
        Ju[:, k] = (carts.derivative(graph, x, u + e) - carts.derivative(graph, x, u - e)) / (2 * h)
    return J, Ju


def test_linearisation_matches_finite_differences_and_thesis_coefficients():
    g = carts.SpringGraph.chain()
    eq = g.chain_equilibrium()
    assert np.allclose(eq[1], 500 * np.array([math.cos(math.pi / 4), math.sin(math.pi / 4)]))
    A, B = carts.linearize(g, eq)
    x_eq = carts.pack_state(eq, np.zeros_like(eq))
    J, Ju = fd_jacobian(g, x_eq, np.zeros(4))
    assert np.max(np.abs(A - J)) < 1e-6
    assert np.max(np.abs(B - Ju)) < 1e-6
    # (3.8): every spring/damper coefficient is k/(2m), h/(2m) with the signs of (3.10)
    k, h, m = 0.1, 0.1, 0.2
    row = np.array([-k, -h, -k, -h, k, h, k, h]) / (2 * m)
    for r in (1, 3):
        assert np.allclose(A[r], row, atol=1e-15)
    for r in (5, 7):
        assert np.allclose(A[r], -row, atol=1e-15)
    assert np.allclose(B[[1, 3, 5, 7], [0, 1, 2, 3]], 1 / m)
    Ab, Bb = carts.cart_blocks(g, A, B)
    assert np.allclose(Bb[0][1], 0) and np.allclose(Bb[1][0], 0)
    assert np.linalg.matrix_rank(Ab[0][0]) < 4  # A_ii singular (finding 1)


def test_linearisation_is_general_pretension_velocities_and_chains():
    rng = np.random.default_rng(0)
    case = CaseStudy(masses_kg=(0.2, 0.3, 0.25), spring=SpringParams(0.2, 0.05, 400.0))
    g = carts.SpringGraph.chain(case)
    pos = g.chain_equilibrium() + rng.normal(0, 60, (3, 2))   # springs not at rest
    vel = rng.normal(0, 30, (3, 2))                            # carts moving
    A, B = carts.linearize(g, pos, vel)
    J, Ju = fd_jacobian(g, carts.pack_state(pos, vel), np.zeros(6))
    assert np.max(np.abs(A - J)) < 1e-6
    assert np.max(np.abs(B - Ju)) < 1e-6
    Ab, _ = carts.cart_blocks(g, A, B)
    assert np.allclose(Ab[0][2], 0) and np.allclose(Ab[2][0], 0)  # no spring 0-2
    assert g.neighbours(1) == [0, 2]


def test_me_zoh_keeps_zero_pattern_and_equals_exact_zoh_without_coupling():
    tau = 0.2
    g3 = carts.SpringGraph.chain(CaseStudy(masses_kg=(0.2, 0.2, 0.2)))
    A, B = carts.linearize(g3, g3.chain_equilibrium())
    sizes, isizes = [4, 4, 4], [2, 2, 2]
    Ad, Bd = discretization.me_zoh(A, B, sizes, isizes, tau)
    Adb = partition(Ad, sizes, sizes)
    Bdb = partition(Bd, sizes, isizes)
    Ab = partition(A, sizes, sizes)
    from scipy.linalg import expm
    for i in range(3):
        assert np.allclose(Adb[i][i], expm(Ab[i][i] * tau), atol=1e-14)
        for j in range(3):
            assert np.any(Adb[i][j] != 0) == np.any(Ab[i][j] != 0)
            if i != j:
                assert np.all(Bdb[i][j] == 0)
    # without coupling (k = h = 0) ME-ZOH equals exact ZOH
    g0 = carts.SpringGraph.chain(CaseStudy(spring=SpringParams(0.0, 0.0, 500.0)))
    A0, B0 = carts.linearize(g0, g0.chain_equilibrium())
    Am, Bm = discretization.me_zoh(A0, B0, [4, 4], [2, 2], tau)
    Ae, Be = discretization.exact_zoh(A0, B0, tau)
    assert np.max(np.abs(Am - Ae)) < 1e-12 and np.max(np.abs(Bm - Be)) < 1e-12


def test_me_zoh_difference_to_exact_zoh_with_coupling_is_reported():
    g = carts.SpringGraph.chain()
    A, B = carts.linearize(g, g.chain_equilibrium())
    Am, Bm = discretization.me_zoh(A, B, [4, 4], [2, 2], 0.2)
    Ae, Be = discretization.exact_zoh(A, B, 0.2)
    dA, dB = np.max(np.abs(Am - Ae)), np.max(np.abs(Bm - Be))
    print(f"\nME-ZOH vs exact ZOH (tau = 0.2 s): max |dA| = {dA:.3e}, max |dB| = {dB:.3e}")
    # Coupling terms are O(k tau^2 / m): visible but small at these parameters.
    assert 1e-4 < dA < 0.05 and 1e-4 < dB < 0.05
    # Both discrete models are stable-or-marginal like the continuous one.
    assert np.max(np.abs(np.linalg.eigvals(Am))) <= 1 + 1e-6


def run_open_loop(model, x0_dev, duration_s=20.0, dt=0.2):
    sim = ns.Simulation()
    g = carts.SpringGraph.chain()
    if model == "nonlinear":
        plant = carts.SpringCarts(sim, g, x0_dev)
        out = []
        for k in range(int(duration_s / dt) + 1):
            sim.run(k * dt + 1e-12)
            out.append(plant.deviation)
        return np.array(out)
    A, B = carts.linearize(g, g.chain_equilibrium())
    Phi, _ = discretization.exact_zoh(A, B, dt)
    x = np.array(x0_dev, float)
    out = []
    for _ in range(int(duration_s / dt) + 1):
        out.append(x.copy())
        x = Phi @ x
    return np.array(out)


def test_nonlinear_and_linear_models_agree_for_small_deviations():
    small = THESIS_X0_DEVIATION * (1.0 / 240.0)   # 1 mm
    nl = run_open_loop("nonlinear", small)
    lin = run_open_loop("linear", small)
    err = np.max(np.abs(nl - lin))
    # second-order effect: |dx|^2 / l0 ~ 1 mm^2 / 500 mm
    assert err < 5e-3, err


def test_nonlinear_vs_linear_for_the_thesis_initial_displacement():
    nl = run_open_loop("nonlinear", THESIS_X0_DEVIATION)
    lin = run_open_loop("linear", THESIS_X0_DEVIATION)
    pos = [0, 2, 4, 6]
    err = np.max(np.abs(nl[:, pos] - lin[:, pos]))
    print(f"\nopen loop, x0 = (240, -240) mm, 20 s: max position difference "
          f"nonlinear - linear = {err:.1f} mm")
    # A 340 mm displacement across the spring is not small: the models differ
    # by tens of mm (the linear model has no restoring force across the spring).
    assert 10.0 < err < 400.0


def test_model_comparison_prints_and_draws(tmp_path, capsys):
    from dpc.casestudy import model_comparison
    out = tmp_path / "cmp.png"
    assert model_comparison.main(["--out", str(out), "--duration", "4"]) == 0
    text = capsys.readouterr().out
    assert "initial deviation (240, -240) mm" in text
    assert out.stat().st_size > 10_000


def test_the_nonlinear_plant_is_3_7_in_deviations():
    """``setup.plant: nonlinear``: its derivative is (3.7) at equilibrium +
    state, so it matches the linear model (3.9) to second order near the
    equilibrium, and differs across the spring, where (3.9) has no force."""
    from dpc.casestudy.model import carts_model
    from dpc.casestudy.plants import carts_plant_registry

    case = CaseStudy()
    model = carts_model(case)
    sim = ns.Simulation(seed=0)
    plant = carts_plant_registry.create("nonlinear", sim=sim, model=model, case=case,
                                        x0=np.zeros(8))
    u = np.array([3.0, -2.0, 1.0, 4.0])
    for scale in (1e-3, 1e-2):
        dx = scale * np.array([5.0, 1.0, -3.0, 2.0, 4.0, -1.0, 2.0, 0.5])
        lin = model.A_cont @ dx + model.B_cont @ u
        # the error of the linearisation is second order in the deviation
        assert np.max(np.abs(plant.derivative(0.0, dx, u) - lin)) < 0.1 * scale ** 2
    # 240 mm across the spring (the thesis's start): the spring, stretched from
    # 500 mm to sqrt(500^2 + 2 240^2) = 604.6 mm, pulls cart 1 with
    # k (l - l0) = 10.46 mN along the spring's new direction; (3.9) gives 0
    x = np.array([0, 0, 0, 0, 240, 0, -240, 0], float)
    l = np.hypot(500.0, 240 * np.sqrt(2))
    force = case.spring.k_el * (l - 500.0)
    acc1 = plant.derivative(0.0, x, np.zeros(4))[[1, 3]]
    assert np.hypot(*acc1) * 0.2 == pytest.approx(force, rel=1e-9)
    assert np.allclose((model.A_cont @ x)[[1, 3]], 0.0, atol=1e-12)
