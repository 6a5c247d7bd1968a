"""Experiment files: validation errors name file, line, column and field,
several at once; the thesis's files validate."""
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.experiments import ExperimentError, parse_override, validate

ROOT = Path(__file__).resolve().parents[1]

BROKEN = {
    "wrong_type.yaml": ("name: t\nduration_s: sixty\nsetup:\n  kind: dpc_carts\n",
                        [(2, "duration_s", "number")]),
    "unknown_key.yaml": ("name: t\nduration_s: 10\nsetup:\n  kind: dpc_carts\n  horizn: 3\n",
                         [(5, "setup.horizn", "unknown key")]),
    "missing_field.yaml": ("name: t\nsetup:\n  kind: dpc_carts\n",
                           [(1, "duration_s", "required")]),
    "negative_delay.yaml": ("name: t\nduration_s: 10\nnetworks:\n  uwb:\n    model: constant\n"
                            "    delay_s: -0.2\nsetup:\n  kind: dpc_carts\n",
                            [(6, "networks.uwb.delay_s", "delay must be >= 0")]),
    "network_wrong_type.yaml": ("name: t\nduration_s: 10\nnetworks:\n  uwb:\n    model: gaussian\n"
                                "    mean_s: fast\n  l: {model: constant, delay_s: 0.1, "
                                "loss: {model: bernoulli, p: high}}\nsetup:\n  kind: dpc_carts\n",
                                [(6, "networks.uwb.mean_s", "valid number"),
                                 (7, "networks.l.loss.p", "valid number")]),
    "bad_syntax.yaml": ("name: t\nduration_s: [10\nsetup: {kind: dpc_carts}\n",
                        [(3, "(syntax)", "bad YAML")]),
}


@pytest.mark.parametrize("fname", sorted(BROKEN))
def test_broken_files_report_line_and_field(tmp_path, fname, capsys):
    text, expected = BROKEN[fname]
    path = tmp_path / fname
    path.write_text(text)
    with pytest.raises(ExperimentError) as err:
        validate(path)
    issues = err.value.issues
    for line, field, words in expected:
        found = [i for i in issues if i.line == line and i.field == field and words in i.message]
        assert found, issues
    assert all(str(i).startswith(f"{path}:{i.line}:{i.column}: ") for i in issues)
    before = sorted(tmp_path.iterdir())
    assert main(["validate", str(path)]) == 1
    assert f"{path}:{expected[0][0]}:" in capsys.readouterr().err
    assert sorted(tmp_path.iterdir()) == before      # nothing written


def test_several_errors_are_reported_at_once(tmp_path):
    path = tmp_path / "many.yaml"
    path.write_text("name: t\nduration_s: -1\nseed: x\ncolour: red\nnetworks:\n  n: {model: wifi}\n"
                    "setup:\n  kind: dpc_carts\n  design: {alpha: 2}\n")
    with pytest.raises(ExperimentError) as err:
        validate(path)
    fields = {i.field for i in err.value.issues}
    assert {"duration_s", "seed", "colour", "networks.n.model", "setup.design.alpha"} <= fields
    lines = [i.line for i in err.value.issues]
    assert lines == sorted(lines) and lines[0] == 2


def test_thesis_files_validate_and_overrides_apply():
    files = sorted((ROOT / "experiments" / "thesis").glob("*.yaml"))
    assert len(files) >= 2
    assert main(["validate", *map(str, files)]) == 0
    loc, value = parse_override("setup.design.kaux_decay=0.98")
    exp, plugin, params = validate(files[0], {loc: value})
    assert params.design.kaux_decay == 0.98 and exp.seed == 0


def test_every_experiment_file_validates():
    files = sorted((ROOT / "experiments").rglob("*.yaml"))
    files = [f for f in files if "sweeps" not in f.parts]   # sweep files: test_sweep.py
    assert len(files) >= 9
    assert main(["validate", *map(str, files)]) == 0


def test_the_plant_parameters_of_a_file_reach_the_design_and_the_plant(tmp_path):
    """``setup.case``: masses, spring, period and noise of the case study."""
    import numpy as np

    from netsim.core.kernel import Simulation

    exp, plugin, params = validate(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml", {
        ("setup", "case", "masses_kg"): [0.4, 0.25], ("setup", "case", "spring", "k_el"): 0.05})
    d = plugin.design(params)
    # (3.8): the input gain of each cart is 1/m, its spring term k/2m at 45 degrees
    assert d.B_cont[1, 0] == pytest.approx(1 / 0.4) and d.B_cont[5, 2] == pytest.approx(1 / 0.25)
    assert d.A_cont[1, 0] == pytest.approx(-0.05 / (2 * 0.4))
    built = plugin.build(Simulation(seed=0), params, {})
    assert np.array_equal(built.loop.plant.B, d.B)


def test_the_centralised_baseline_runs_from_a_file(tmp_path):
    """The baseline of 4.8 as an experiment: no overshoot, no infeasible QP, and
    at least as fast as DPC in 6.1's conditions (it has no tubes)."""
    import json

    assert main(["run", str(ROOT / "experiments/baseline_centralized_mpc.yaml"), "--out",
                 str(tmp_path / "c"), "--quiet", "--set", "outputs.figures=false"]) == 0
    m = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert m["qp"]["solves"] == 150 and m["qp"]["infeasible"] == 0
    # DAQP (the default QP backend) ends on a vertex: a bound it plans to is
    # met with equality, and the plant then exceeds it by rounding (7e-12 mm/s
    # of 80 mm/s measured); Clarabel's interior point stayed 1e-8 inside
    assert all(v <= 1e-9 for v in m["max_violation"].values()), m["max_violation"]
    assert m["agents"]["agent2"]["axes"]["x"]["overshoot_mm"] == 0.0
    assert m["settling_time_s"] <= 7.4      # 6.1's DPC settles in 7.4 s


def test_controller_execution_time_from_a_file(tmp_path):
    """``setup.controller_exec_time``: the controller's CPU time delays every
    input by exactly that much (TrueTime's execution segments)."""
    from netsim.logs import read_log

    assert main(["run", str(ROOT / "experiments/thesis/6_4_robust_dpc.yaml"), "--out",
                 str(tmp_path / "e"), "--quiet", "--set", "duration_s=5", "--set",
                 "outputs.figures=false", "--set",
                 "setup.controller_exec_time={model: constant, time_s: 0.05}"]) == 0
    log = list(read_log(tmp_path / "e" / "run.mcap"))
    jobs = [p for tp, _, p in log if tp == "/tasks/agent2/controller" and p["kind"] == "job"]
    acts = [t / 1e9 for tp, t, _ in log if tp == "/robot2/actuator/actuate"]
    assert all(abs(j["finish_s"] - j["release_s"] - 0.05) < 1e-9 for j in jobs)
    assert acts[:3] == pytest.approx([0.28, 0.48, 0.68])   # released at k tau + 30 ms
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: t\nduration_s: 5\nsetup:\n  kind: dpc_carts\n"
                   "  controller_exec_time: {model: quantum}\n")
    with pytest.raises(ExperimentError) as err:
        validate(bad)
    assert err.value.issues[0].line == 5 and "unknown execution-time model" in str(err.value)
