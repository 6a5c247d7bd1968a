"""The benchmark scripts run (small sizes, no timing asserted: speed targets
are read from their output, never asserted in tests)."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from procs import ENV

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize("script, args, expected", [
    ("kernel.py", ["--messages", "2000", "--periods", "200", "--repeat", "1", "--tasks", "100",
                   "--horizon", "0.2"],
     "overhead bare/netsim"),
    ("plants.py", ["--duration", "5", "--repeat", "1"], "sim-s/s (target >= 200)"),
    ("dpc.py", ["--duration", "5"], "speed-up over cvxpy"),
    ("experiment.py", ["--repeat", "1"], "x its floor"),
    ("log_write.py", ["--duration", "5", "--repeat", "1"], "same bytes: yes"),
    ("sweep.py", ["--runs", "4", "--duration", "2"], "speed-up"),
    ("tube_step.py", ["--repeats", "1"], "tube DPC / robust DPC per step"),
    ("networks.py", ["--frames", "50", "--repeat", "1"], "overhead bare/netsim"),
    ("agents.py", ["--sizes", "2", "3", "--duration", "1", "--repeat", "2", "--min-cpu", "0"],
     "cost per agent-step at M = 3"),
])
def test_benchmark_script_runs(script, args, expected):
    out = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True,
                         text=True, timeout=300, env=ENV)   # this checkout, whatever is installed
    assert out.returncode == 0, out.stderr
    assert expected in out.stdout


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_instruction_counts_run():
    out = subprocess.run([sys.executable, str(BENCH / "instructions.py"), "--frames", "20", "can"],
                         capture_output=True, text=True, timeout=300, env=ENV)
    assert out.returncode == 0, out.stderr
    assert "instructions/frame" in out.stdout and "netsim/bare" in out.stdout


def _networks_benchmark():
    import importlib.util
    spec = importlib.util.spec_from_file_location("bench_networks", BENCH / "networks.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module      # its dataclasses look their module up
    spec.loader.exec_module(module)
    return module


NETWORKS = _networks_benchmark()


@pytest.mark.parametrize("medium", list(NETWORKS.MEDIA))
def test_network_benchmark_pairs_deliver_the_same_frames(medium):
    """Each medium's netsim side and bare SimPy twin deliver the same packets
    (every field), at the same nanosecond, in the same order (what the
    benchmark times)."""
    ours = NETWORKS.deliveries(NETWORKS.netsim_run(NETWORKS.MEDIA[medium], 30).take())
    bare = NETWORKS.deliveries(NETWORKS.MEDIA[medium].bare(30))
    assert len(ours) == 4 * 30
    assert len({d[1] for d in ours}) == 4 * 30          # every packet once
    assert ours == bare
    assert NETWORKS.check(medium, 30) == 120
