"""The UWB positioning system (thesis 3.1): tags on the robots report the
position of P at 10 Hz with noise v, over a network with the measured delay;
optionally the position-dependent bias of the raw system and its
least-squares polynomial calibration (3.1.2, (3.2)).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from netsim import GaussianDelayNetwork, Network, Node, Sensor, Simulation

from .params import UWB_DELAY_MEAN_S, UWB_DELAY_STD_S, UWB_RATE_HZ, NoiseParams


#: The name of the default UWB network (:func:`uwb_network`).
UWB_NETWORK = "uwb"


def uwb_network(
    sim: Simulation,
    name: str = UWB_NETWORK,
    mean_s: float = UWB_DELAY_MEAN_S,
    std_s: float = UWB_DELAY_STD_S,
) -> Network:
    """The measurement path: Gaussian delay, 206.2 ms mean, 41.4 ms std (3.1.1)."""
    return GaussianDelayNetwork(sim, name, mean_s=mean_s, std_s=std_s)


@dataclass(frozen=True)
class BiasField:
    """A position-dependent bias of the raw UWB positions (mm).

    The thesis shows (Fig. 3.3) biases that change across the arena and grow
    near the window (x > 1000 mm) but gives no numbers; this smooth field is
    this project's stand-in, of the same order (tens of mm). Arena
    coordinates in mm, origin at the centre (4.3).
    """

    amplitude_mm: float = 40.0
    window_mm: float = 60.0

    def __call__(self, p: np.ndarray) -> np.ndarray:
        p = np.atleast_2d(p)
        x, y = p[:, 0] / 1000.0, p[:, 1] / 1000.0
        a = self.amplitude_mm
        window = self.window_mm / (1.0 + np.exp(-8.0 * (x - 0.6)))
        bx = a * (0.5 * x + 0.3 * x * y - 0.4 * y**2) + window
        by = a * (-0.6 * y + 0.5 * x**2 - 0.2 * x * y) - 0.5 * window
        return np.column_stack([bx, by])


def monomials(p: np.ndarray, degree: int) -> np.ndarray:
    """Regressors of (3.2): all x^a y^b with a + b <= degree, shape (n, terms)."""
    p = np.atleast_2d(p) / 1000.0  # metres keep the LS problem well conditioned
    cols = [
        p[:, 0] ** a * p[:, 1] ** b
        for total in range(degree + 1)
        for a, b in ((a, total - a) for a in range(total, -1, -1))
    ]
    return np.column_stack(cols)


@dataclass
class PolynomialCalibration:
    """Least-squares polynomial map from raw UWB to true positions (3.2).

    ``theta_x`` and ``theta_y`` minimise ||X_true - F^T theta||^2 as in 3.1.2.
    """

    degree: int
    theta_x: np.ndarray
    theta_y: np.ndarray

    @classmethod
    def fit(cls, raw: np.ndarray, true: np.ndarray, degree: int = 3) -> "PolynomialCalibration":
        F = monomials(raw, degree)
        theta_x = np.linalg.lstsq(F, true[:, 0], rcond=None)[0]
        theta_y = np.linalg.lstsq(F, true[:, 1], rcond=None)[0]
        return cls(degree, theta_x, theta_y)

    def __call__(self, raw: np.ndarray) -> np.ndarray:
        F = monomials(raw, self.degree)
        out = np.column_stack([F @ self.theta_x, F @ self.theta_y])
        return out[0] if np.ndim(raw) == 1 else out


def calibration_survey(
    noise: NoiseParams,
    bias: BiasField,
    rng: np.random.Generator,
    n_side: int = 7,
    samples: int = 500,
    half_width_mm: float = 900.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The survey of 3.1.2: a grid of test points (the thesis used 50, ~30 cm
    apart), ``samples`` raw readings at each; returns (raw, true) arrays."""
    v = noise.measurement_noise()
    grid = np.linspace(-half_width_mm, half_width_mm, n_side)
    points = np.array(list(itertools.product(grid, grid)))
    true = np.repeat(points, samples, axis=0)
    raw = true + bias(true) + v.sample_many(rng, len(true))
    return raw, true


class UwbTag:
    """A UWB tag on robot ``robot``: a 10 Hz sensor task on ``node`` that sends
    the position of P plus noise v (and optionally the raw system's bias,
    corrected by a calibration) over ``network`` to ``dst``.

    Parameters
    ----------
    output : callable(x) -> (2,)
        The P position of the tagged robot from the plant state.
    bias : BiasField, optional
        Raw-system bias; without it the tag reports calibrated-quality data
        (noise v only, as the thesis's controllers see it).
    calibration : callable, optional
        Applied to the raw reading (3.2).
    """

    def __init__(
        self,
        node: Node,
        plant,
        output: Callable[[np.ndarray], np.ndarray],
        dst: Node | str,
        network: Network | None,
        *,
        name: str = "uwb",
        port: str = "meas",
        noise: NoiseParams | None = None,
        rate_hz: float = UWB_RATE_HZ,
        offset_s: float = 0.0,
        bias: BiasField | None = None,
        calibration: Callable[[np.ndarray], np.ndarray] | None = None,
    ) -> None:
        noise = noise or NoiseParams()
        if bias is None:
            raw = output
        else:

            def raw(x: np.ndarray) -> np.ndarray:
                p = output(x)
                return p + bias(p)[0]

        self.calibration = calibration
        self.sensor = Sensor(
            node,
            plant,
            dst,
            network=network,
            port=port,
            name=name,
            period_s=1.0 / rate_hz,
            offset_s=offset_s,
            output=raw,
            noise=noise.measurement_noise(),
            transform=calibration,
        )
        self.task = self.sensor.task
