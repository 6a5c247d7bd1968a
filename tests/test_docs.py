"""docs/api.md: its code blocks run, and it quotes the example file as it is."""
import re
import sys
import types
from pathlib import Path

import pytest

import netsim
from netsim.examples import servo_can

ROOT = Path(__file__).resolve().parents[1]


def python_blocks(path):
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_api_page_quotes_the_example_file_verbatim():
    text = (ROOT / "docs" / "api.md").read_text()
    assert Path(servo_can.__file__).read_text() in text


def test_api_page_code_blocks_run(monkeypatch):
    monkeypatch.chdir(ROOT)
    module = types.ModuleType("docs_api")
    monkeypatch.setitem(sys.modules, "docs_api", module)
    namespace = module.__dict__
    blocks = python_blocks(ROOT / "docs" / "api.md")
    assert len(blocks) >= 4
    for block in blocks:
        exec(compile(block, "docs/api.md", "exec"), namespace)
    # the response-time block: measured maxima equal the analysis
    assert [t.stats.max_response_s for t in (namespace["hi"], namespace["mid"], namespace["lo"])] \
        == pytest.approx(netsim.response_time_analysis([0.003, 0.003, 0.005],
                                                       [0.007, 0.012, 0.020]), abs=1e-12)
    netsim.controller_registry.unregister("bang_bang")


def test_dpc_page_code_block_runs(monkeypatch):
    monkeypatch.chdir(ROOT)
    blocks = python_blocks(ROOT / "docs" / "dpc.md")
    assert blocks
    namespace = {"__name__": "docs_dpc"}
    for block in blocks:
        exec(compile(block, "docs/dpc.md", "exec"), namespace)
    assert all(a.stats.qp_failures == 0 for a in namespace["loop"].agents)
    assert abs(namespace["loop"].plant.state).max() < 1.0


def test_architecture_page_code_block_runs(monkeypatch):
    monkeypatch.chdir(ROOT)
    blocks = python_blocks(ROOT / "docs" / "architecture.md")
    assert len(blocks) == 1
    namespace = {"__name__": "docs_architecture"}
    exec(compile(blocks[0], "docs/architecture.md", "exec"), namespace)
    net = namespace["net"]
    # every second packet dropped: of 100 samples in 5 s, 50 delivered, 50 dropped
    assert (net.stats.sent, net.stats.delivered, net.stats.dropped) == (100, 50, 50)
    assert "every_other" not in netsim.network_registry


def test_readme_snippet_runs(monkeypatch):
    monkeypatch.chdir(ROOT)
    for block in python_blocks(ROOT / "README.md"):
        exec(compile(block, "README.md", "exec"), {"__name__": "readme"})


def test_tutorial_experiment_validates_runs_and_its_log_reads(tmp_path, monkeypatch):
    from netsim.experiments import validate
    from netsim.experiments.runner import run_experiment

    text = (ROOT / "docs" / "tutorial.md").read_text()
    yaml_blocks = re.findall(r"```yaml\n(.*?)```", text, flags=re.S)
    assert len(yaml_blocks) == 1
    mine = tmp_path / "my.yaml"
    mine.write_text(yaml_blocks[0])
    exp, plugin, params = validate(mine)
    assert exp.networks["radio"]["loss"]["p"] == 0.1 and params.design.kaux_decay == 0.97
    m = run_experiment(mine, tmp_path / "mine", progress=False)
    assert m["packets"]["radio"]["dropped"] > 0
    # the tutorial's Python reads a 6.4 run in runs/6_4
    monkeypatch.chdir(tmp_path)
    run_experiment(ROOT / "experiments/thesis/6_4_robust_dpc.yaml", tmp_path / "runs/6_4",
                   overrides={("outputs", "figures"): False}, progress=False)
    for block in python_blocks(ROOT / "docs" / "tutorial.md"):
        exec(compile(block, "docs/tutorial.md", "exec"), {"__name__": "tutorial"})
