"""A run's BLAS threads: one unless asked otherwise, restored afterwards."""
from threadpoolctl import threadpool_info

from netsim.core.threads import blas_threads
from netsim.experiments import runner


def _blas() -> list[int]:
    return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]


def test_blas_threads_limits_inside_the_block_and_restores_after():
    before = _blas()
    assert before    # numpy's OpenBLAS at least
    with blas_threads(1):
        assert set(_blas()) == {1}
    assert _blas() == before
    with blas_threads(None):
        assert _blas() == before


def test_a_run_uses_one_blas_thread_unless_asked(monkeypatch):
    seen = []
    monkeypatch.setattr(runner, "_run", lambda *a: seen.append(_blas()) or {})
    before = _blas()
    runner.run_experiment("x.yaml", "out")
    runner.run_experiment("x.yaml", "out", blas_threads=0)
    assert set(seen[0]) == {1} and seen[1] == before and _blas() == before


def test_the_environment_sets_a_runs_blas_threads(monkeypatch):
    import pytest

    from netsim import ConfigurationError
    from netsim.core.threads import run_blas_threads

    monkeypatch.delenv("NETSIM_BLAS_THREADS", raising=False)
    assert run_blas_threads() == 1
    monkeypatch.setenv("NETSIM_BLAS_THREADS", "0")
    assert run_blas_threads() == 0
    seen = []
    monkeypatch.setattr(runner, "_run", lambda *a: seen.append(_blas()) or {})
    runner.run_experiment("x.yaml", "out")
    assert seen[0] == _blas()          # 0: left as it was
    monkeypatch.setenv("NETSIM_BLAS_THREADS", "two")
    with pytest.raises(ConfigurationError, match="NETSIM_BLAS_THREADS"):
        run_blas_threads()
