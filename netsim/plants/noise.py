"""Noise models for sensors and process disturbances."""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any, Mapping, Sequence

import numpy as np

from ..core import cache
from ..core.registry import Registry
from ..errors import ConfigurationError, SimulationError

noise_registry: Registry["NoiseModel"] = Registry("noise model")

#: Moment-matched parameters already computed (they are deterministic).
_MATCHED: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


class NoiseModel(ABC):
    """Additive noise of a sensor or a process disturbance.

    Contract:

    1. ``dim`` is the length of every draw;
    2. ``sample(rng)`` returns one draw, a float array of shape ``(dim,)``,
       drawn only from ``rng`` (the stream of the sensor or disturbance);
    3. a concrete model is registered in :data:`noise_registry` under the
       name that ``{"model": <name>, ...}`` specs use.
    """

    dim: int

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> np.ndarray:
        """One draw."""


@noise_registry.register("gaussian")
class GaussianNoise(NoiseModel):
    """Zero-mean (or ``mean``) Gaussian noise with covariance ``cov``,
    optionally truncated to the box ``[low, high]`` by redrawing.

    Parameters
    ----------
    cov : array (d, d) or (d,) or float
        Covariance (a vector or number means a diagonal).
    mean : array (d,), optional
    low, high : array (d,), optional
        Box bounds; draws outside it are rejected and redrawn, as the thesis
        does for w and v (3.3), (3.6).
    match_moments : bool
        Make the truncated draws have mean ``mean`` and covariance ``cov``
        (instead of truncating a Gaussian with those moments).
    """

    def __init__(self, cov: Any, mean: Any = None, low: Any = None, high: Any = None,
                 match_moments: bool = False) -> None:
        cov = np.atleast_1d(np.asarray(cov, dtype=float))
        if cov.ndim == 1:
            cov = np.diag(cov)
        if cov.shape[0] != cov.shape[1]:
            raise ConfigurationError(f"covariance must be square, got shape {cov.shape}")
        if not np.allclose(cov, cov.T):
            raise ConfigurationError("covariance must be symmetric")
        eig = np.linalg.eigvalsh(cov)
        if eig.min() < -1e-12 * max(1.0, eig.max()):
            raise ConfigurationError("covariance must be positive semidefinite "
                                     f"(eigenvalue {eig.min():g})")
        self.dim = cov.shape[0]
        self.cov = cov
        self.mean = np.zeros(self.dim) if mean is None else np.asarray(mean, dtype=float)
        # A square root that works for singular covariances too.
        w, v = np.linalg.eigh(cov)
        self._sqrt = v * np.sqrt(np.clip(w, 0.0, None))
        self.low = None if low is None else as_vector(low, self.dim, "noise box low")
        self.high = None if high is None else as_vector(high, self.dim, "noise box high")
        if self.low is not None and self.high is not None and np.any(self.low > self.high):
            raise ConfigurationError("noise box: low must be <= high")
        # the box as (low, high) float pairs, -inf/inf where open: _inside's test
        # on a draw's few floats (two comparisons and two .all() on arrays cost
        # 3.6 us a draw, four times the draw itself)
        self._bounds = list(zip(
            [-math.inf] * self.dim if self.low is None else self.low.tolist(),
            [math.inf] * self.dim if self.high is None else self.high.tolist()))
        #: The mean and covariance the draws should have.
        self.target_mean = self.mean.copy()
        self.target_cov = cov.copy()
        if match_moments and (self.low is not None or self.high is not None):
            self.check_matchable()
            self._match_moments()

    def check_matchable(self) -> None:
        """Refuse target moments that no noise truncated to the box can have
        (:class:`~netsim.errors.ConfigurationError`): the truncated family tends
        to the uniform law on the box as it widens, so no variance past the
        uniform's, ``(high - low)**2 / 12``, and no mean outside the box can be
        matched. (The check of ``match_moments``, without its cost.)"""
        if self.low is None or self.high is None:
            return
        for i in range(self.dim):
            lo, hi = self.low[i], self.high[i]
            m, var = self.target_mean[i], self.target_cov[i, i]
            if (var > 0 and not lo < m < hi) or var >= (hi - lo) ** 2 / 12:
                raise ConfigurationError(
                    f"noise: component {i} cannot have mean {m:g} and variance {var:g} "
                    f"inside the box [{lo:g}, {hi:g}]: noise truncated there has its mean "
                    f"inside and a variance below the uniform law's, (high - low)**2 / 12 "
                    f"= {(hi - lo) ** 2 / 12:g} (match_moments)")

    def _match_moments(self, n: int = 400_000, iterations: int = 30) -> None:
        """Choose the untruncated mean and covariance so that the *truncated*
        draws have ``target_mean`` and ``target_cov`` (a measured covariance,
        such as the thesis's Q and R, is that of already bounded noise).

        Fixed-point iteration on Monte-Carlo moments with common random
        numbers from a fixed internal seed, so the result is deterministic.
        """
        key = (self.target_mean.tobytes(), self.target_cov.tobytes(),
               None if self.low is None else self.low.tobytes(),
               None if self.high is None else self.high.tobytes())
        hit = _MATCHED.get(key)
        if hit is None:   # another process may have computed it: the disk cache
            disk_key = cache.key("matched_moments", *key, n, iterations, code=(__file__,))
            found = cache.load(disk_key)
            if isinstance(found, tuple) and len(found) == 3:
                hit = _MATCHED[key] = found
        if hit is not None:
            self.mean, self.cov, self._sqrt = (a.copy() for a in hit)
            return
        with cache.computing():     # (the same bits whatever the caller's BLAS threads)
            self._iterate_moments(n, iterations)
        _MATCHED[key] = (self.mean.copy(), self.cov.copy(), self._sqrt.copy())
        cache.store(disk_key, _MATCHED[key])

    def _iterate_moments(self, n: int, iterations: int) -> None:
        """:meth:`_match_moments`' fixed point: sets ``mean``, ``cov`` and
        ``_sqrt``, or raises if it diverges."""
        z = np.random.default_rng(20210901).standard_normal((n, self.dim))
        mean, cov = self.target_mean.copy(), self.target_cov.copy()
        for it in range(iterations):
            if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))):
                break                   # diverged: refused below
            w, v = np.linalg.eigh(cov)
            x = mean + z @ (v * np.sqrt(np.clip(w, 0, None))).T
            # the draws inside the box, column by column: the same mask as
            # np.all(x >= low, axis=1) (comparisons are exact), 15x faster, for
            # numpy reduces a short inner axis slowly (0.8 of the 2.3 s a cold
            # 6.4 run spent here)
            ok = np.ones(n, bool)
            for i in range(self.dim):
                col = x[:, i]
                if self.low is not None:
                    ok &= col >= self.low[i]
                if self.high is not None:
                    ok &= col <= self.high[i]
            xs = x[ok]
            m_err = self.target_mean - xs.mean(axis=0)
            c_err = self.target_cov - np.cov(xs.T).reshape(self.dim, self.dim)
            mean = mean + m_err
            cov = cov + c_err
            if np.max(np.abs(c_err)) < 1e-5 * np.max(np.abs(self.target_cov)) and \
                    np.max(np.abs(m_err)) < 1e-5 * np.sqrt(np.max(np.diag(self.target_cov))):
                break
        if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))) or \
                np.linalg.eigvalsh(cov).min() < -1e-9 * max(1.0, float(np.max(np.abs(cov)))):
            # (a target near the uniform law's variance: no Gaussian truncated there has it)
            raise ConfigurationError(
                f"noise: no truncated Gaussian in the box [{self.low}, {self.high}] has "
                f"mean {self.target_mean} and covariance {self.target_cov.tolist()} "
                "(the moment matching diverged); ask for a smaller covariance or a wider box")
        self.mean = mean
        self.cov = cov
        w, v = np.linalg.eigh(cov)
        self._sqrt = v * np.sqrt(np.clip(w, 0.0, None))

    def _inside(self, x: np.ndarray) -> bool:
        # (a NaN is outside, as the arrays' comparisons had it)
        for v, (lo, hi) in zip(x.tolist(), self._bounds):
            if not lo <= v <= hi:
                return False
        return True

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        for _ in range(100_000):
            x = self.mean + self._sqrt @ rng.standard_normal(self.dim)
            if self._inside(x):
                return x
        raise SimulationError("truncated Gaussian: the box has (almost) no probability mass")

    def sample_many(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """``n`` draws as an (n, d) array (vectorised rejection)."""
        out = np.empty((0, self.dim))
        while len(out) < n:
            m = max(16, int(1.2 * (n - len(out))))
            x = self.mean + rng.standard_normal((m, self.dim)) @ self._sqrt.T
            ok = np.ones(m, bool)
            if self.low is not None:
                ok &= np.all(x >= self.low, axis=1)
            if self.high is not None:
                ok &= np.all(x <= self.high, axis=1)
            out = np.vstack([out, x[ok]])
        return out[:n]


@noise_registry.register("box_corners")
class BoxCornerNoise(NoiseModel):
    """Draws at the corners of the box [low, high]: the worst case a bounded
    noise can be, for stress runs (a linear error system's extreme reachable
    values are reached by vertex sequences).

    Each corner is a uniformly random vertex, held for ``hold`` draws (1: a
    new vertex every draw; large: a constant, which is the worst case for an
    error that integrates the noise).
    """

    def __init__(self, low: Any, high: Any, hold: int = 1) -> None:
        self.low = np.atleast_1d(np.asarray(low, dtype=float))
        self.high = as_vector(high, self.low.size, "box high")
        if np.any(self.low > self.high) or not np.all(np.isfinite(self.low)) \
                or not np.all(np.isfinite(self.high)):
            raise ConfigurationError("box corners: need finite low <= high")
        if hold < 1:
            raise ConfigurationError(f"box corners: hold must be >= 1, got {hold}")
        self.dim = self.low.size
        self.hold = int(hold)
        self._left = 0
        self._corner = self.low

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        if self._left == 0:
            pick = rng.random(self.dim) < 0.5
            self._corner = np.where(pick, self.high, self.low)
            self._left = self.hold
        self._left -= 1
        return self._corner.copy()


def as_noise(value: NoiseModel | Mapping[str, Any] | None) -> NoiseModel | None:
    """A noise model from an instance, ``{"model": name, **params}`` or None."""
    if value is None or isinstance(value, NoiseModel):
        return value
    params = dict(value)
    name = params.pop("model", "gaussian")
    return noise_registry.create(name, **params)


def as_vector(value: Sequence[float] | np.ndarray | float, dim: int, what: str) -> np.ndarray:
    """A float vector of length ``dim`` (scalars broadcast), or a clear error."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(dim, float(arr))
    if arr.shape != (dim,):
        raise ConfigurationError(f"{what}: expected {dim} values, got shape {arr.shape}")
    return arr
