"""The disk cache of set-up results: what is loaded equals what is computed,
and a change of inputs or code, a torn entry or ``off`` never serves a stale
or broken result."""
import pickle
import subprocess
import sys

import numpy as np

from netsim.core import cache


def test_a_design_from_disk_equals_the_computed_one(tmp_path, monkeypatch):
    code = ("import pickle, sys\n"
            "from dpc.casestudy.model import carts_model\n"
            "from dpc.mpc import design as dsg\n"
            "from dpc.mpc.references import initial_references\n"
            "from dpc.mpc.report import report\n"
            "from dpc.plugin.robust_study import ROBUST_SETTINGS, START\n"
            "import numpy as np\n"
            "d = dsg.cached_design(carts_model(), ROBUST_SETTINGS)\n"
            "x0 = np.zeros(8); x0[4], x0[6] = START[1]\n"
            "init = initial_references(d, x0)\n"
            "sys.stdout.buffer.write(pickle.dumps((report(d), d.agents[1].Z.A, "
            "d.agents[1].Z.b, d.agents[1].K, init.horizon, init.x_ref[1])))\n")
    env = {**__import__("os").environ, "NETSIM_CACHE_DIR": str(tmp_path)}
    first = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env, check=True)
    names = sorted(p.name.split("-")[0] for p in tmp_path.glob("*.pkl"))
    assert names == ["algorithm_4_1", "design"]
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, env=env,
                            check=True)
    a, b = pickle.loads(first.stdout), pickle.loads(second.stdout)
    assert a[0] == b[0] and a[4] == b[4]
    for x, y in zip(a[1:4] + a[5:], b[1:4] + b[5:]):
        assert np.array_equal(x, y)


def test_keys_change_with_inputs_and_code(tmp_path):
    src = tmp_path / "algo.py"
    src.write_text("x = 1\n")
    k1 = cache.key("thing", (1.0, 2.0), code=(str(src),))
    assert cache.key("thing", (1.0, 2.0), code=(str(src),)) == k1
    assert cache.key("thing", (1.0, 2.5), code=(str(src),)) != k1
    src2 = tmp_path / "algo2.py"
    src2.write_text("x = 2\n")
    assert cache.key("thing", (1.0, 2.0), code=(str(src2),)) != k1


def test_torn_entries_are_recomputed_and_off_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("NETSIM_CACHE_DIR", str(tmp_path))
    cache.store("x-1", {"a": np.arange(3)})
    assert np.array_equal(cache.load("x-1")["a"], np.arange(3))
    (tmp_path / "x-1.pkl").write_bytes(b"\x80\x05garbage")
    assert cache.load("x-1") is None
    assert cache.load("absent") is None
    monkeypatch.setenv("NETSIM_CACHE_DIR", "off")
    cache.store("y-1", 1)
    assert cache.load("y-1") is None and not (tmp_path / "y-1.pkl").exists()


def test_matched_noise_from_disk_draws_the_same(tmp_path, monkeypatch):
    from netsim.plants import noise

    monkeypatch.setenv("NETSIM_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(noise, "_MATCHED", {})
    spec = dict(cov=[[845.0, 360.0], [360.0, 566.0]], low=[-95, -75], high=[90, 80],
                match_moments=True)
    a = noise.GaussianNoise(**spec)
    assert len(list(tmp_path.glob("matched_moments-*.pkl"))) == 1
    monkeypatch.setattr(noise, "_MATCHED", {})       # a new process: only the disk
    b = noise.GaussianNoise(**spec)
    ra, rb = np.random.default_rng(5), np.random.default_rng(5)
    assert np.array_equal(a.sample_many(ra, 1000), b.sample_many(rb, 1000))


#: A child that runs 6.4 for 3 simulated s with the given BLAS threads (0: the
#: libraries' own, two on a 2-core machine) and prints a hash of its log's messages.
_RUN = """
import hashlib, sys, tempfile
from pathlib import Path
from mcap.reader import make_reader
from netsim.experiments.runner import run_experiment
with tempfile.TemporaryDirectory() as out:
    run_experiment("{file}", out, 0, {{("outputs", "figures"): False, ("duration_s",): 3.0}},
                   progress=False, blas_threads={threads})
    h = hashlib.sha256()
    with open(Path(out) / "run.mcap", "rb") as fh:
        for _, channel, msg in make_reader(fh).iter_messages(log_time_order=False):
            h.update(channel.topic.encode() + msg.log_time.to_bytes(8, "little") + msg.data)
    print(h.hexdigest())
"""


def test_a_run_logs_the_same_whoever_filled_the_cache(tmp_path):
    """The design, Algorithm 4.1 and the matched noise are computed on one BLAS
    thread whatever the caller's (cache.computing): an entry left by a caller
    with more threads (two sum a product in another order: 3.6e-16 apart in
    Algorithm 4.1's references here) must not change a later run's log. Run
    A fills an empty cache on the libraries' own threads; run B, pinned,
    reads it; run C computes everything afresh (the cache off). B's and C's
    logs' messages must be the same bytes."""
    from pathlib import Path
    file = Path(__file__).resolve().parents[1] / "experiments/thesis/6_4_robust_dpc.yaml"
    env = {**__import__("os").environ, "NETSIM_CACHE_DIR": str(tmp_path)}

    def run(threads: int, cache_dir: str) -> str:
        proc = subprocess.run([sys.executable, "-c", _RUN.format(file=file, threads=threads)],
                              capture_output=True, text=True, check=True,
                              env={**env, "NETSIM_CACHE_DIR": cache_dir})
        return proc.stdout.strip()

    run(0, str(tmp_path))       # (its own log may differ: its run has two threads)
    assert sorted(p.name.split("-")[0] for p in tmp_path.glob("*.pkl")) == \
        ["algorithm_4_1", "design", "matched_moments", "matched_moments"]
    assert run(1, str(tmp_path)) == run(1, "off")
