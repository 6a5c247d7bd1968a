"""LMIs on Clarabel's PSD cone: a known SDP, K_aux (Assumption 1), P0 (4.15)
and the scaling factors of 4.6; each result verified independently."""

import numpy as np
import pytest

from dpc.casestudy import carts
from dpc.mpc import discretization, lmi


def test_sdp_layer_solves_known_problems():
    # min t s.t. [[t, 1], [1, t]] >= 0  ->  t = 1
    sdp = lmi.SDP()
    t = sdp.scalar()
    one = np.ones((1, 1))
    sdp.psd(lmi.block([[t, one], [one, t]]))
    sdp.minimize(t)
    assert sdp.solve()[0] == pytest.approx(1.0, abs=1e-7)
    # min trace X s.t. X >= A  ->  X = A  (checks the svec layout off the diagonal)
    A = np.array([[2.0, 0.7, -0.3], [0.7, 1.0, 0.2], [-0.3, 0.2, 0.5]])
    sdp = lmi.SDP()
    X = sdp.symmetric(3)
    sdp.psd(X - A)
    sdp.minimize(
        lmi.Affine(np.zeros((1, 1)), {k: np.trace(c).reshape(1, 1) for k, c in X.coeffs.items()})
    )
    assert np.allclose(X.value(sdp.solve()), A, atol=1e-6)


@pytest.fixture(scope="module")
def model():
    g = carts.SpringGraph.chain()
    A, B = carts.linearize(g, g.chain_equilibrium())
    return discretization.me_zoh(A, B, [4, 4], [2, 2], 0.2)


def test_kaux_is_block_diagonal_and_every_closed_loop_is_schur(model):
    A, B = model
    res = lmi.kaux_lmi(A, B, [4, 4], [2, 2], decay=0.95)
    print(
        f"\nK_aux: rho(F) = {res.rho_F:.4f}, rho(F_11) = {res.rho_Fii[0]:.4f}, "
        f"rho(F_22) = {res.rho_Fii[1]:.4f}, LMI min eig = {res.lmi_min_eig:.2e}"
    )
    assert np.all(res.K[:2, 4:] == 0) and np.all(res.K[2:, :4] == 0)
    F = A + B @ res.K
    assert np.max(np.abs(np.linalg.eigvals(F))) < 0.95 + 1e-6
    for i in range(2):
        assert np.max(np.abs(np.linalg.eigvals(F[4 * i : 4 * i + 4, 4 * i : 4 * i + 4]))) < 1
    assert res.lmi_min_eig > 0


def test_terminal_weight_satisfies_4_15_with_margin(model):
    A, B = model
    k = lmi.kaux_lmi(A, B, [4, 4], [2, 2], decay=0.95)
    term = lmi.terminal_weight(k.F, k.K, np.eye(8), np.eye(4), [4, 4])
    P0 = np.block([[term.P_blocks[0], np.zeros((4, 4))], [np.zeros((4, 4)), term.P_blocks[1]]])
    lhs = P0 - k.F.T @ P0 @ k.F - (np.eye(8) + k.K.T @ k.K)
    margin = np.linalg.eigvalsh(0.5 * (lhs + lhs.T)).min()
    print(f"\n(4.15) smallest eigenvalue: {margin:.3e}")
    assert margin > 0 and np.all(np.linalg.eigvalsh(P0) > 0)


def test_scaling_factors_meet_their_rows():
    C = np.array([[0.0, 0.6], [0.5, 0.0]])  # M^P + I of a 2-agent case
    l = lmi.scaling_factors(C, [0, 1], margin=0.05)
    assert np.all(C @ l <= 0.95 * l + 1e-9) and np.all(l >= 1 - 1e-9)
    with pytest.raises(lmi.LMIError, match="no scaling factors"):
        lmi.scaling_factors(np.array([[0.0, 1.2], [1.1, 0.0]]), [0, 1])  # M^P not Hurwitz


def test_assumption_1_violation_is_reported(model):
    A, B = model
    with pytest.raises(lmi.LMIError, match="Assumption 1 fails"):
        lmi.kaux_lqr(A, B, [4, 4], [2, 2], [0.01, 1.0, 0.01, 1.0], 1.0)


def test_a_failed_design_lmi_names_its_step_and_the_models_scaling():
    """tau = 1e-12 s makes B's entries 1e-37 against A's 1: Clarabel gives up,
    and the message says which LMI (K_aux, 4.3, its decay) and why, where it
    said "Clarabel: NumericalError" alone."""
    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.casestudy.params import CaseStudy
    from dpc.mpc.design import design
    with pytest.raises(lmi.LMIError) as err:
        design(carts_model(CaseStudy(tau_s=1e-12)), THESIS_SETTINGS)
    message = str(err.value)
    assert message.startswith("K_aux by the LMI of 4.3 with rho(F) <= kaux_decay = 0.95: "
                              "Clarabel: ")
    assert "a span no solver resolves" in message and "tau_s" in message
