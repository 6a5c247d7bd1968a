"""Issue 12: every bad input gets a clear error, located at its file and line,
before anything runs: no hang, no traceback, no silently different
experiment. One test (or one parametrized case) per kind of mistake; the
property-based counterpart is tests/test_fuzz_inputs.py."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import netsim as ns
from netsim.cli import main
from netsim.core.draws import MAX_TRIES
from netsim.errors import ConfigurationError, NetsimError, SchedulingError, SimulationError
from netsim.experiments import ExperimentError, load_yaml, validate
from netsim.experiments.runner import run_experiment
from netsim.networks.delay import GaussianDelay
from netsim.sweeps.loading import load_sweep
from netsim.sweeps.plugins import import_plugin
from time_limit import time_limit

ROOT = Path(__file__).resolve().parents[1]
TOY = Path(__file__).resolve().parent / "sweep_toy.py"
CSV = ROOT / "experiments" / "data" / "uwb_delay_table_3_1.csv"

HEAD = "name: t\nduration_s: 10\n"
CARTS = "setup:\n  kind: dpc_carts\n"


def no_hang(seconds: int = 20):
    """Fail (with :class:`time_limit.Hang`) instead of waiting for ever."""
    return time_limit(seconds)


def refused(path: Path, load=validate) -> list:
    """The issues of a file that must not validate (within a time bound), each
    printed as ``file:line:column: field: message``."""
    with no_hang(), pytest.raises(ExperimentError) as err:
        load(path)
    issues = err.value.issues
    assert issues
    for i in issues:
        assert str(i).startswith(f"{path}:{i.line}:{i.column}: ") and i.line >= 1, i
    return issues


def expect(issues: list, line: int, field: str, *words: str) -> None:
    """One issue at ``line`` of ``field`` whose message has every word."""
    found = [i for i in issues if i.line == line and i.field == field
             and all(w in i.message for w in words)]
    assert found, "\n".join(map(str, issues))


def write(tmp_path: Path, text: str | bytes, name: str = "bad.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text)
    return path


# -- numbers: finite, and numbers (not booleans) --------------------------------------------

NUMBERS = {
    "infinite_duration": ("name: t\nduration_s: .inf\n" + CARTS, 2, "duration_s", "finite"),
    "nan_duration": ("name: t\nduration_s: .nan\n" + CARTS, 2, "duration_s", "finite"),
    # 1e10 s validated, then ran for ever; past 2**22 s the ns grid is not exact
    "endless_duration": ("name: t\nduration_s: 1.0e+10\n" + CARTS, 2, "duration_s",
                         "at most 4194304 s", "nanosecond grid"),
    "bool_duration": ("name: t\nduration_s: true\n" + CARTS, 2, "duration_s", "boolean"),
    "bool_seed": ("name: t\nseed: true\nduration_s: 1\n" + CARTS, 2, "seed", "boolean"),
    "nan_constant_delay": (HEAD + "networks:\n  n:\n    model: constant\n    delay_s: .nan\n"
                           + CARTS, 6, "networks.n.delay_s", "finite"),
    "inf_gaussian_std": (HEAD + "networks:\n  n:\n    model: gaussian\n    mean_s: 0.2\n"
                         "    std_s: .inf\n" + CARTS, 7, "networks.n.std_s", "finite"),
    "nan_gaussian_mean": (HEAD + "networks:\n  n:\n    model: gaussian\n    mean_s: .nan\n"
                          "    std_s: 0.1\n" + CARTS, 6, "networks.n.mean_s", "finite"),
    "bool_delay": (HEAD + "networks:\n  n:\n    model: constant\n    delay_s: true\n" + CARTS,
                   6, "networks.n.delay_s", "boolean"),
    "nan_inline_empirical": (HEAD + "networks:\n  n:\n    model: empirical\n"
                             "    values_s: [0.1, .nan]\n" + CARTS, 6,
                             "networks.n.values_s.1", "finite"),
    "negative_inline_empirical": (HEAD + "networks:\n  n:\n    model: empirical\n"
                                  "    values_s: [0.1, -0.2]\n" + CARTS, 6,
                                  "networks.n.values_s", ">= 0", "value 2"),
    "infinite_mass": (HEAD + CARTS + "  case:\n    masses_kg: [.inf, 0.2]\n", 6,
                      "setup.case.masses_kg.0", "finite"),
    "zero_mass": (HEAD + CARTS + "  case:\n    masses_kg: [0.2, 0]\n", 6,
                  "setup.case.masses_kg.1", "greater than 0"),
    "negative_mass": (HEAD + CARTS + "  case:\n    masses_kg: [-1, 0.2]\n", 6,
                      "setup.case.masses_kg.0", "greater than 0"),
    "infinite_gain": (HEAD + CARTS + "  design:\n    lqr_r: .inf\n", 6, "setup.design.lqr_r",
                      "finite"),
    "bool_gain": (HEAD + CARTS + "  case:\n    spring:\n      k_el: true\n", 7,
                  "setup.case.spring.k_el", "boolean"),
    "infinite_period": (HEAD + CARTS + "  case:\n    tau_s: .inf\n", 6, "setup.case.tau_s",
                        "finite"),
    "bool_horizon": (HEAD + CARTS + "  horizon: true\n", 5, "setup.horizon", "boolean"),
    "infinite_exec_time": (HEAD + CARTS + "  controller_exec_time: .inf\n", 5,
                           "setup.controller_exec_time", "finite"),
    "bool_exec_time": (HEAD + CARTS + "  controller_exec_time: true\n", 5,
                       "setup.controller_exec_time", "boolean", "constant, gaussian"),
    "nan_tdma_slot": (HEAD + "networks:\n  n: {model: tdma, rate_bps: 1.0e6, slot_s: .nan, "
                      "schedule: [a]}\n" + CARTS, 4, "networks.n.slot_s", "finite"),
    "negative_overhead": (HEAD + "networks:\n  n: {model: can, overhead_bits: -5}\n" + CARTS,
                          4, "networks.n.overhead_bits", ">= 0"),
    "infinite_flush_period": (HEAD + CARTS + "outputs:\n  flush_period_s: .inf\n", 6,
                              "outputs.flush_period_s", "finite"),
}


def test_numbers_still_accept_integers_and_integral_floats(tmp_path):
    """An int where a float belongs is that float; 3.0 where an int belongs
    (a sweep range's values) is 3."""
    exp, _, params = validate(write(tmp_path, "name: t\nseed: 2.0\nduration_s: 5\n" + CARTS
                                    + "  controller: centralized_mpc\n  horizon: 7.0\n"
                                    + "  case: {masses_kg: [1, 0.2]}\n"))
    assert exp.seed == 2 and exp.duration_s == 5.0 and params.horizon == 7
    assert params.case.masses_kg == (1.0, 0.2)


REPLICA = "setup:\n  kind: dpc_replica\n"

#: Values a field's type admitted that hung a run, ended in an internal error
#: or ran another experiment than the file says: (text, line, field, words).
ZIGBEE = ("networks:\n  uwb:\n    model: zigbee\n    positions:\n"
          "      agent1: [-1.5, 0.0]\n      agent2: [-1.5, 0.0]\n"
          "      tag1: {plant: carts, state: [0, 2], scale_m: 0.001}\n"
          "      tag2: {plant: carts, state: [4, 6], scale_m: 0.001}\n")
BOUNDS = {
    # hangs: an event every 1e-12 s; a QP of 1.2e6 x 4e5 (3.5 TiB)
    "flush_period": (HEAD + CARTS + "outputs: {flush_period_s: 1.0e-12}\n", 5,
                     "outputs.flush_period_s", "greater than or equal to 0.001"),
    "record_period": (HEAD + REPLICA + "  record_period_s: 1.0e-12\n", 5,
                      "setup.record_period_s", "greater than or equal to 0.001"),
    # (centralised MPC at N = 1000 had not set up after 10 minutes, at 5.1 GB)
    "horizon": (HEAD + CARTS + "  controller: centralized_mpc\n  horizon: 100000\n", 6,
                "setup.horizon", "less than or equal to 400"),
    # internal errors: NaN through the design, the Riccati solver's LinAlgError
    "cal_e_shape_zero": (HEAD + CARTS + "  design: {cal_e_shape: [0, 40, 100, 40]}\n", 5,
                         "setup.design.cal_e_shape.0", "greater than 0"),
    "lqr_q_negative": (HEAD + CARTS + "  design: {kaux: lqr, lqr_q: [1, 1, 1, -1]}\n", 5,
                       "setup.design.lqr_q.3", "greater than or equal to 0"),
    # Q = 1000 mm^2 in the +-2 mm box: no truncated Gaussian there has it
    "noise_unmatchable": (HEAD + CARTS + "  process_noise: true\n  case:\n    noise:\n"
                          "      Q: [[1000, 0], [0, 1000]]\n", 7, "setup.case.noise",
                          "variance 1000", "(high - low)**2 / 12 = 1.33333"),
    # other experiments: negative half-widths and bounds ran as if meant
    "tube_E_half": (HEAD + CARTS + "  controller: tube_dpc\n  tube: {E_half: [-20, -5, -20, -5]}\n",
                    6, "setup.tube.E_half.0", "greater than 0"),
    "x_max": (HEAD + CARTS + "  design: {x_max: [-1000, 80, 1000, 80]}\n", 5,
              "setup.design.x_max.0", "greater than 0"),
    "w_bound": (HEAD + CARTS + "  design: {w_bound: [-1, 1]}\n", 5,
                "setup.design.w_bound.0", "greater than or equal to 0"),
    "one_agent": (HEAD + CARTS + "  graph: {kind: chain, agents: 1}\n", 5,
                  "setup.graph.agents", "greater than or equal to 2"),
    # found by an audit on 2026-12-24, each an internal error at run time:
    # 2**1000 is no 64-bit integer, and 10**(peak dBm / 10) overflowed (the peak:
    # 0 dBm less 10 * 10000 * log10(1e-9 m, the nearest distance) = 900000 dBm)
    "backoff_exponent": (HEAD + ZIGBEE + "    max_be: 1000\n" + CARTS, 11,
                         "networks.uwb.max_be", "at most 62", "64-bit"),
    # an offset of a period or more: 60 s in a 60-s run validated and ran open loop
    "control_offset": (HEAD + CARTS + "  controller: robust_dpc\n  control_offset_s: 0.2\n",
                       6, "setup.control_offset_s", "below the control period",
                       "tau_s = 0.2 s"),
    # times past the longest run: 1e300 s overflowed the grid (a traceback, or an
    # unlocated "cannot schedule" at run time)
    "delay_past_the_longest_run": (HEAD + "networks:\n  uwb: {model: constant, delay_s: 1.0e+300}\n"
                                   + CARTS, 4, "networks.uwb.delay_s", "at most 4194304 s"),
    "gaussian_past_the_longest_run": (HEAD + "networks:\n  uwb: {model: gaussian, mean_s: "
                                      "1.0e+300, std_s: 1}\n" + CARTS, 4,
                                      "networks.uwb.mean_s", "at most 4194304 s"),
    "exec_time_past_the_longest_run": (HEAD + CARTS + "  controller_exec_time: 1.0e+300\n", 5,
                                       "setup.controller_exec_time", "at most 4194304 s"),
    "path_loss_gain": (HEAD + ZIGBEE + "    path_loss: {model: truetime, exponent: 10000}\n"
                       + CARTS, 11, "networks.uwb.path_loss", "900000 dBm", "exponent"),
}


@pytest.mark.parametrize("case", sorted(NUMBERS) + [f"bound:{c}" for c in sorted(BOUNDS)])
def test_numbers_are_finite_not_booleans_and_in_their_bounds(tmp_path, case):
    """NUMBERS: finite, not booleans; BOUNDS: values a field's type
    admitted that hung a run, ended in an internal error or ran another
    experiment than the file says."""
    table, key = (BOUNDS, case[6:]) if case.startswith("bound:") else (NUMBERS, case)
    text, line, field, *words = table[key]
    expect(refused(write(tmp_path, text)), line, field, *words)


#: A field the run would not read (it ran as if absent: its metrics equal the
#: run's without it, wall times aside), or could not use: (the text after
#: HEAD, the field's line and name, words of the message, a text where the
#: field is read, which must validate).
DELAY = "networks:\n  uwb: {model: constant, delay_s: 0.6}\n"
CAN = "networks:\n  uwb: {model: can, rate_bps: 1000000}\n"
EDGES = "  graph: {kind: edges, agents: 2, edges: [[1, 2]], positions: [[0, 0], [300, 0]]}\n"
ONE_GOAL = "  goals:\n    times_s: [0]\n    positions: [[[50, 50], [0, 0]]]\n"
TWO_GOALS = ("  goals:\n    times_s: [0, 3]\n    positions: [[[50, 50], [0, 0]], "
             "[[0, 0], [0, 0]]]\n")
UNREAD = {
    "horizon": (CARTS + "  controller: dpc\n  horizon: 7\n", 6, "setup.horizon",
                ["'dpc' does not read it", "centralized_mpc"],
                CARTS + "  controller: centralized_mpc\n  horizon: 7\n"),
    "offset_carts": (CARTS + "  controller: dpc\n  control_offset_s: 0.07\n", 6,
                     "setup.control_offset_s", ["each measurement's arrival"],
                     CARTS + "  controller: robust_dpc\n  control_offset_s: 0.07\n"),
    "offset_central": (CARTS + "  controller: centralized_mpc\n  control_offset_s: 0.07\n",
                       6, "setup.control_offset_s", ["'centralized_mpc'"],
                       CARTS + "  controller: tube_dpc\n  control_offset_s: 0.07\n"),
    "known_start": (CARTS + "  controller: robust_dpc\n  known_start: true\n", 6,
                    "setup.known_start", ["only tube_dpc's observers"],
                    CARTS + "  controller: tube_dpc\n  known_start: true\n"),
    "tube": (CARTS + "  controller: dpc\n  tube:\n    age_s: 0.2\n", 7, "setup.tube.age_s",
             ["setup.tube is tube_dpc's design"],
             CARTS + "  controller: tube_dpc\n  tube:\n    age_s: 0.2\n"),
    "tube_replica": (REPLICA + "  controller: robust_dpc\n  tube: {L: 0.5}\n", 6,
                     "setup.tube.L", ["'robust_dpc' does not read it"],
                     REPLICA + "  controller: tube_dpc\n  tube: {L: 0.5}\n"),
    "design_under_tube": (CARTS + "  controller: tube_dpc\n  design:\n    q0: 2\n"
                          "    alpha: 0.5\n", 8, "setup.design.alpha",
                          ["only x_max, u_max, q0, r0, kappa, qp_backend"],
                          CARTS + "  controller: robust_dpc\n  design:\n    q0: 2\n"
                          "    alpha: 0.5\n"),
    "design_under_tube_replica": (REPLICA + "  controller: tube_dpc\n  design: "
                                  "{cal_e_shape: [1, 1, 1, 1]}\n", 6,
                                  "setup.design.cal_e_shape", ["tube_dpc's design"],
                                  REPLICA + "  controller: dpc\n  design: "
                                  "{cal_e_shape: [1, 1, 1, 1]}\n"),
    "noise_bounds_nominal": (CARTS + "  controller: robust_dpc\n  design:\n"
                             "    v_bound: [3, 3]\n", 7, "setup.design.v_bound",
                             ["design.robust: false", "(5.8)"],
                             CARTS + "  controller: robust_dpc\n  design:\n"
                             "    robust: true\n    v_bound: [3, 3]\n"),
    "lqr_under_lmi": (CARTS + "  design: {lqr_q: [5, 0, 5, 0]}\n", 5,
                      "setup.design.lqr_q", ["design.kaux: lmi does not read it"],
                      CARTS + "  design: {kaux: lqr, lqr_q: [5, 0, 5, 0], lqr_r: 0.1}\n"),
    "decay_under_lqr": (CARTS + "  design: {kaux: lqr, kaux_objective: feasibility}\n", 5,
                        "setup.design.kaux_objective", ["it is kaux: lmi's"],
                        CARTS + "  design: {kaux_objective: feasibility}\n"),
    "corner_hold": (CARTS + "  case: {noise: {corner_hold: 3}}\n", 5,
                    "setup.case.noise.corner_hold", ["Gaussian"],
                    CARTS + "  case: {noise: {corners: true, corner_hold: 3}}\n"),
    "match_moments": (CARTS + "  case: {noise: {corners: true, match_moments: false}}\n", 5,
                      "setup.case.noise.match_moments", ["at the corners"],
                      CARTS + "  case: {noise: {match_moments: false}}\n"),
    "R_without_v": (CARTS + "  case: {noise: {R: [[3, 0], [0, 3]]}}\n", 5,
                    "setup.case.noise.R", ["measurement_noise is off"],
                    CARTS + "  measurement_noise: true\n  case: {noise: {R: [[3, 0], [0, 3]]}}\n"),
    "w_box_without_w": (REPLICA + "  process_noise: false\n  case: {noise: {w_low: [-1, -1]}}\n",
                        6, "setup.case.noise.w_low", ["process_noise is off"],
                        REPLICA + "  controller: tube_dpc\n  process_noise: false\n"
                        "  case: {noise: {w_low: [-1, -1]}}\n"),
    "l0_with_edges": (CARTS + EDGES + "  case: {spring: {l0_mm: 300}}\n", 6,
                      "setup.case.spring.l0_mm", ["graph.positions"],
                      CARTS + "  case: {spring: {l0_mm: 300}}\n"),
    "rate_one_waypoint": (CARTS + ONE_GOAL + "    max_rate_mm_s: 5\n", 8,
                          "setup.goals.max_rate_mm_s", ["no later one to ramp to"],
                          CARTS + TWO_GOALS + "    max_rate_mm_s: 5\n"),
    "measurement_bits": (CARTS + "  measurement_bits: 999\n", 5, "setup.measurement_bits",
                         ["without a sensor_network"],
                         CAN + CARTS + "  sensor_network: uwb\n  measurement_bits: 999\n"),
    "bits_on_a_delay": (DELAY + CARTS + "  sensor_network: uwb\n  measurement_bits: 999\n",
                        8, "setup.measurement_bits", ["whatever a frame's size"],
                        CAN + CARTS + "  sensor_network: uwb\n  measurement_bits: 999\n"),
    "radio_to_itself": (ZIGBEE + CARTS + "  sensor_network: uwb\n", 13,
                        "setup.sensor_network", ["nothing from a node to itself",
                                                 "tag_nodes: true"],
                        ZIGBEE + CARTS + "  sensor_network: uwb\n  tag_nodes: true\n"),
    "older_than_age": (DELAY + CARTS + "  controller: tube_dpc\n  sensor_network: uwb\n", 8,
                       "setup.sensor_network", ["0.5 s is not above the least delay",
                                                "(0.6 s)"],
                       DELAY.replace("0.6", "0.3") + CARTS + "  controller: tube_dpc\n"
                       "  sensor_network: uwb\n"),
    "central_tag_nodes": (CARTS + "  controller: centralized_mpc\n  tag_nodes: true\n", 6,
                          "setup.tag_nodes", ["centralised baseline"],
                          CARTS + "  tag_nodes: true\n"),
    "central_goals": (CARTS + "  controller: centralized_mpc\n" + TWO_GOALS, 6, "setup.goals",
                      ["path tracking needs"], CARTS + TWO_GOALS),
    "predictor": (REPLICA + "  controller: dpc\n  predictor: euler\n", 6, "setup.predictor",
                  ["newest measurement", "(5.2)"],
                  REPLICA + "  controller: robust_dpc\n  predictor: euler\n"),
}


@pytest.mark.parametrize("case", sorted(UNREAD))
def test_a_field_the_run_would_not_read_or_use_is_refused(tmp_path, case):
    """Each was accepted and ran as if absent (``horizon: 7`` under dpc, a
    ``tube`` section under robust DPC, LQR weights for the LMI's K_aux, ...)
    or ran without effect (measurements a radio drops, an age bound no
    measurement meets); it is refused at its own line, saying what reads
    it, and the same field where it is read validates."""
    text, line, field, words, accepted = UNREAD[case]
    issues = refused(write(tmp_path, HEAD + text))
    expect(issues, line, field, *words)
    assert len(issues) == 1, issues
    validate(write(tmp_path, HEAD + accepted, "accepted.yaml"))


def test_a_design_mapping_on_the_replica_changes_only_what_it_names(tmp_path):
    """design: {qp_backend: clarabel} switched the replica's robust design
    (chapter 5) to the thesis's nominal one: v_bound (0.5, 0.5) became
    (95, 80)."""
    from dpc.casestudy.designs import ROBUST_SETTINGS
    _, _, params = validate(write(tmp_path, HEAD + REPLICA
                                  + "  design: {qp_backend: clarabel}\n"))
    settings = params.design.settings()
    assert settings.qp_backend == "clarabel"
    assert settings == dataclasses.replace(ROBUST_SETTINGS, qp_backend="clarabel")
    assert settings.robust and settings.v_bound == ROBUST_SETTINGS.v_bound


# -- references -------------------------------------------------------------------------------

def test_a_misspelt_sensor_network_is_refused_naming_the_networks(tmp_path, capsys):
    """Before: validate passed and the run ran without the UWB delay."""
    path = write(tmp_path, HEAD + "networks:\n  uwb: {model: gaussian, mean_s: 0.2, "
                 "std_s: 0.04}\n  radio: {model: ideal}\n" + CARTS + "  sensor_network: uwbb\n")
    expect(refused(path), 8, "setup.sensor_network", "no network 'uwbb'", "defined: radio, uwb")
    assert main(["validate", str(path)]) == 1
    assert f"{path}:8:" in capsys.readouterr().err


def test_a_network_reference_without_a_networks_section_is_refused(tmp_path):
    path = write(tmp_path, HEAD + CARTS + "  sensor_network: uwb\n")
    expect(refused(path), 5, "setup.sensor_network", "no network 'uwb'", "(none)")


def test_a_misspelt_uwb_network_of_the_replica_is_refused(tmp_path):
    path = write(tmp_path, HEAD + "networks:\n  uwb: {model: ideal}\nsetup:\n"
                 "  kind: dpc_replica\n  uwb_network: uwv\n")
    expect(refused(path), 7, "setup.uwb_network", "no network 'uwv'", "defined: uwb")


def test_a_netsim_only_setup_checks_its_network_references_too(tmp_path):
    import_plugin(str(TOY))
    path = write(tmp_path, HEAD + "networks:\n  radio: {model: ideal}\nsetup:\n"
                 "  kind: toy_loop\n  sensor_network: raido\n")
    expect(refused(path), 7, "setup.sensor_network", "no network 'raido'", "defined: radio")


def test_a_network_named_like_one_the_setup_builds_is_refused(tmp_path):
    """The replica builds 'uwb' unless uwb_network names one: a file network
    'uwb' that nothing names would be silently unused (and clash at build)."""
    path = write(tmp_path, HEAD + "networks:\n  uwb: {model: ideal}\n  peers: {model: ideal}\n"
                 "setup:\n  kind: dpc_replica\n")
    issues = refused(path)
    expect(issues, 4, "networks.uwb", "builds a network 'uwb'")
    expect(issues, 5, "networks.peers", "builds a network 'peers'")


def test_an_unknown_setup_kind_of_any_type_is_located(tmp_path):
    expect(refused(write(tmp_path, HEAD + "setup:\n  kind: [dpc_carts]\n")), 4, "setup.kind",
           "unknown setup", "dpc_carts, dpc_replica")
    expect(refused(write(tmp_path, HEAD + "setup:\n  horizon: 3\n")), 3, "setup.kind",
           "missing 'kind'")


def test_a_tdma_slot_owner_that_is_no_node_is_refused_before_the_run(tmp_path):
    """Node names are known once the setup is built: the run stops there,
    before writing anything, at the schedule's line."""
    import_plugin(str(TOY))
    path = write(tmp_path, HEAD + "networks:\n  bus: {model: tdma, rate_bps: 1.0e6, "
                 "slot_s: 0.01,\n        schedule: [sensor, contoller]}\nsetup:\n"
                 "  kind: toy_loop\n  sensor_network: bus\n")
    validate(path)
    out = tmp_path / "out"
    with pytest.raises(ExperimentError) as err:
        run_experiment(path, out, progress=False)
    expect(err.value.issues, 5, "networks.bus.schedule.1", "no node 'contoller'",
           "actuator, controller, sensor")
    assert not out.exists()


def test_an_irt_row_for_a_port_its_receiver_lacks_is_refused_before_the_run(tmp_path):
    """A misspelt port in a PROFINET IRT row would leave the row unused and
    its frames on NRT, silently: refused once the mailboxes exist, at the
    port's line, listing the receiver's mailboxes; the right port runs."""
    import_plugin(str(TOY))
    text = (HEAD.replace("10", "1") + "networks:\n  bus: {model: profinet, rate_bps: 1.0e6, "
            "nrt_bits: 1000,\n     links: [[sensor, controller]],\n     irt_schedule: "
            "[{port: PORT, src: sensor, dst: controller, start_s: 0, transmission_s: 1.0e-4}]}"
            "\nsetup:\n  kind: toy_loop\n  sensor_network: bus\n")
    path = write(tmp_path, text.replace("PORT", "maes"))
    validate(path)
    out = tmp_path / "out"
    with pytest.raises(ExperimentError) as err:
        run_experiment(path, out, progress=False)
    expect(err.value.issues, 6, "networks.bus.irt_schedule.0.port",
           "node 'controller' has no mailbox 'maes'", "its mailboxes: meas")
    assert not out.exists()
    run_experiment(write(tmp_path, text.replace("PORT", "meas"), "ok.yaml"), out,
                   progress=False)
    assert (out / "metrics.json").exists()


NAMED = {   # a network naming nodes or ports of a built setup: (spec, line, field, words)
    # each name at its own place: the pair and the end, not an index into a sorted list
    "profinet_link": ("{model: profinet, rate_bps: 1.0e6, nrt_bits: 1000,\n"
                      "        links: [[ghost, controller], [sensor, controller]]}", 5,
                      "networks.bus.links.0.0", "no node 'ghost'"),
    "switched_member": ("{model: switched_ethernet, rate_bps: 1.0e6,\n"
                        "        switches: {s1: [sensor, controller, ghost]}}", 5,
                        "networks.bus.switches.s1.2", "no node 'ghost'"),
    # a misspelt node in a per-node delay would silently get no delay
    "pre_delay_node": ("{model: ideal,\n        pre_delay_s: {sensor: 0.01, snesor: 0.02}}", 5,
                       "networks.bus.pre_delay_s.snesor", "no node 'snesor'"),
    "post_delay_node": ("{model: can, rate_bps: 1.0e6,\n        post_delay_s: {contoller: 0.01}}",
                        5, "networks.bus.post_delay_s.contoller", "no node 'contoller'"),
    # found by a packet while the network runs (NetworkError): at the parameter's line
    "tdma_no_slot": ("{model: tdma, rate_bps: 1.0e6, slot_s: 0.01,\n"
                     "        schedule: [controller]}", 5, "networks.bus.schedule",
                     "node 'sensor' owns no slot"),
    "tdma_frame_too_long": ("{model: tdma, rate_bps: 1.0e3, schedule: [sensor],\n"
                            "        slot_s: 0.001}", 5, "networks.bus.slot_s",
                            "frame does not fit a 1000.000 us slot"),
    # a misspelt port would leave the dynamic segment unused
    "flexray_port": ("{model: flexray, rate_bps: 1.0e6, slot_bits: 500, schedule: [sensor],\n"
                     "        dynamic_schedule: [sensor], minislot_bits: 100,"
                     " dynamic_ports: [maes]}", 5, "networks.bus.dynamic_ports.0",
                     "no node has a mailbox 'maes'", "mailboxes: meas"),
}


@pytest.mark.parametrize("case", sorted(NAMED))
def test_names_a_network_gives_are_checked_at_their_own_place(tmp_path, case):
    spec, line, field, *words = NAMED[case]
    import_plugin(str(TOY))
    path = write(tmp_path, HEAD + f"networks:\n  bus: {spec}\nsetup:\n"
                 "  kind: toy_loop\n  sensor_network: bus\n")
    validate(path)
    with pytest.raises(ExperimentError) as err:
        run_experiment(path, tmp_path / "out", progress=False)
    expect(err.value.issues, line, field, *words)


# -- vector lengths ---------------------------------------------------------------------------

LENGTHS = {
    "x0_too_short": (HEAD + CARTS + "  x0_deviation: [0, 0, 0, 240]\n", 5, "setup.x0_deviation",
                     "8 values", "got 4"),
    "x0_too_long": (HEAD + CARTS + "  x0_deviation: [0, 0, 0, 0, 0, 0, 0, 0, 1]\n", 5,
                    "setup.x0_deviation", "8 values", "got 9"),
    "p0_three_robots": (HEAD + "setup:\n  kind: dpc_replica\n"
                        "  p0_deviation: [[0, 0], [1, 1], [2, 2]]\n", 5, "setup.p0_deviation",
                        "at most 2 items"),
    "theta0_one": (HEAD + "setup:\n  kind: dpc_replica\n  theta0: [0.0]\n", 5,
                   "setup.theta0.1", "required"),
    "three_masses": (HEAD + CARTS + "  case:\n    masses_kg: [0.2, 0.2, 0.2]\n", 6,
                     "setup.case.masses_kg", "one mass per agent (2), got 3"),
    "goal_positions_per_time": (HEAD + CARTS + "  goals:\n    times_s: [0, 20]\n"
                                "    positions: [[[0, 0], [0, 0]]]\n", 7,
                                "setup.goals.positions", "one entry per time", "got 1"),
    "goal_positions_per_agent": (HEAD + CARTS + "  goals:\n    times_s: [0]\n"
                                 "    positions: [[[0, 0]]]\n", 7, "setup.goals.positions",
                                 "per agent (2)", "got 1"),
    # a first time after 0 ran as 0
    "goal_first_time": (HEAD + CARTS + "  goals:\n    times_s: [4]\n"
                        "    positions: [[[0, 0], [0, 0]]]\n", 6, "setup.goals.times_s",
                        "must begin at 0", "got 4"),
    "goal_times_decrease": (HEAD + CARTS + "  goals:\n    times_s: [10, 0]\n"
                            "    positions: [[[0, 0], [0, 0]], [[0, 0], [0, 0]]]\n", 6,
                            "setup.goals.times_s", "increase"),
    "noise_box_upside_down": (HEAD + CARTS + "  case:\n    noise:\n      v_low: [100, -75]\n", 6,
                              "setup.case.noise", "low must be <= high"),
    "covariance_not_symmetric": (HEAD + CARTS + "  case:\n    noise:\n"
                                 "      R: [[845, 1], [360, 566]]\n", 6, "setup.case.noise",
                                 "symmetric"),
}


@pytest.mark.parametrize("case", sorted(LENGTHS))
def test_vector_lengths_fit_the_plant_and_the_agents(tmp_path, case):
    """Before: x0_deviation of the wrong length was a numpy traceback at run."""
    text, line, field, *words = LENGTHS[case]
    expect(refused(write(tmp_path, text)), line, field, *words)


# -- files named by a file ----------------------------------------------------------------------

def test_an_empirical_network_file_is_relative_to_the_experiment_file(tmp_path, monkeypatch):
    folder = tmp_path / "exp"
    (folder / "data").mkdir(parents=True)
    (folder / "data" / "d.csv").write_text(CSV.read_text())
    path = write(folder, "name: t\nduration_s: 2\nnetworks:\n  uwb: {model: empirical, "
                 "file: data/d.csv, column: delay_ms, scale_s: 0.001}\n" + CARTS
                 + "  sensor_network: uwb\noutputs: {figures: false, mcap: false}\n",
                 "e.yaml")
    monkeypatch.chdir(tmp_path)        # not the experiment's folder
    exp, _, _ = validate(path)
    assert exp.networks["uwb"]["file"] == str(folder / "data" / "d.csv")
    m = run_experiment(path, tmp_path / "out", progress=False)
    assert m["packets"]["uwb"]["delivered"] > 0


CSVS = {
    "nan": ("test,delay_ms\n1,200\n2,nan\n", "line 3", "not a finite number"),
    "inf": ("test,delay_ms\n1,inf\n", "line 2", "not a finite number"),
    "text": ("test,delay_ms\n1,fast\n", "line 2", "'fast'"),
    # the file's own line, comments counted (was "data row 3" for line 5)
    "commented": ("# a table\ntest,delay_ms\n# ms\n1,200\n2,nan\n", "line 5", "finite"),
    # DictReader kept the last of the two, silently
    "twice": ("test,delay_ms,delay_ms\n1,200,300\n", "named 2 times"),
    "negative": ("test,delay_ms\n1,200\n2,-10\n", ">= 0", "value 2 of 2"),
    "no_column": ("test,delay\n1,200\n", "no column 'delay_ms'",),
    "binary": (b"\x89PNG\r\n\x1a\n\xff\xfe", "not a UTF-8 text file"),
    "nul": (b"test,delay_ms\n1,\x00200\n", "not a finite number"),
}


@pytest.mark.parametrize("case", sorted(CSVS))
def test_an_empirical_network_file_must_parse_at_validation(tmp_path, case):
    """Before: a NaN was an OverflowError after set-up, with a partial run.mcap."""
    content, *words = CSVS[case]
    csv = tmp_path / "d.csv"
    csv.write_bytes(content if isinstance(content, bytes) else content.encode())
    path = write(tmp_path, HEAD + "networks:\n  uwb:\n    model: empirical\n    file: d.csv\n"
                 "    column: delay_ms\n" + CARTS)
    expect(refused(path), 6, "networks.uwb.file", str(csv), *words)


def test_a_missing_network_file_is_refused_with_its_resolved_path(tmp_path):
    path = write(tmp_path, HEAD + "networks:\n  uwb:\n    model: empirical\n"
                 "    file: nowhere.csv\n    column: delay_ms\n" + CARTS)
    expect(refused(path), 6, "networks.uwb.file", f"no such file: {tmp_path / 'nowhere.csv'}")
    (tmp_path / "data").mkdir()         # a folder was "no such file" too
    path = write(tmp_path, HEAD + "networks:\n  uwb:\n    model: empirical\n"
                 "    file: data\n    column: delay_ms\n" + CARTS)
    expect(refused(path), 6, "networks.uwb.file", f"a folder, not a file: {tmp_path / 'data'}")


# -- delay models that cannot loop ------------------------------------------------------------

LOOPS = {
    "negative_mean": ("mean_s: -1\n    std_s: 0.1", "networks.n.mean_s", "below min_s"),
    "mean_below_min": ("mean_s: 0.1\n    std_s: 0.0\n    min_s: 0.2", "networks.n.mean_s",
                       "below min_s"),
    "nan_std": ("mean_s: 0.2\n    std_s: .nan", "networks.n.std_s", "finite"),
    "negative_std": ("mean_s: 0.2\n    std_s: -0.1", "networks.n.std_s", ">= 0"),
}


@pytest.mark.parametrize("case", sorted(LOOPS))
def test_a_gaussian_delay_that_would_loop_for_ever_is_refused(tmp_path, case):
    """Before: validate passed and run hung in the truncation's redraw loop."""
    params, field, words = LOOPS[case]
    path = write(tmp_path, HEAD + "networks:\n  n:\n    model: gaussian\n    " + params + "\n"
                 + CARTS)
    expect(refused(path), 6 if field.endswith("mean_s") else 7, field, words)


def test_a_gaussian_execution_time_that_would_loop_for_ever_is_refused(tmp_path):
    path = write(tmp_path, HEAD + CARTS + "  controller_exec_time: {model: gaussian, "
                 "mean_s: -1, std_s: 0}\n")
    expect(refused(path), 5, "setup.controller_exec_time", "mean_s (-1.0) is below min_s")


def test_the_truncated_sampler_gives_up_after_a_bounded_number_of_tries():
    """A model built around the check (its fields set after construction)
    stops with a SimulationError instead of hanging."""
    delay = GaussianDelay(0.2, 0.04)
    object.__setattr__(delay, "mean_s", -1e3)
    rng = np.random.default_rng(0)
    with no_hang(), pytest.raises(SimulationError, match=f"in {MAX_TRIES} tries"):
        delay.sample(rng)
    time = ns.GaussianTime(0.001, 0.0)
    object.__setattr__(time, "mean_s", float("nan"))
    with no_hang(), pytest.raises(SimulationError):
        time.sample(rng, 0.0)


def test_the_truncated_draws_of_existing_seeds_are_unchanged():
    """Rejection sampling as before: the same numbers for the same stream."""
    rng, ref = np.random.default_rng(7), np.random.default_rng(7)
    delay = GaussianDelay(0.2062, 0.0414)
    expected = []
    while len(expected) < 500:
        d = 0.2062 + 0.0414 * ref.standard_normal()
        if d >= 0.0:
            expected.append(d)
    assert [delay.sample(rng) for _ in range(500)] == expected


def test_a_time_the_kernel_cannot_represent_is_a_scheduling_error():
    """A finite but huge delay (1e300 s) overflows the nanosecond grid."""
    sim = ns.Simulation()
    for bad in (1e300, float("inf"), float("nan")):
        with pytest.raises(SchedulingError, match="cannot"):
            sim.call_in(bad, ns.Phase.DELIVER, print)
        with pytest.raises(SchedulingError, match="cannot"):
            sim.call_at(bad, ns.Phase.DELIVER, print)


# -- messages name fields, not Python internals -------------------------------------------------

MESSAGES = {
    "loss_as_a_name": ("loss: bernoulli", "networks.n.loss",
                       "expected a mapping {model: <loss model>, ...}",
                       "bernoulli, gilbert_elliott"),
    "unknown_loss_parameter": ("loss: {model: gilbert_elliott, p_good_bad: 0.1, p_bad_good: 0.5,"
                               " p: 0.1}", "networks.n.loss.p",
                               "unknown parameter of loss model 'gilbert_elliott'",
                               "known: loss_bad, loss_good, p_bad_good, p_good_bad"),
    "missing_loss_parameter": ("loss: {model: gilbert_elliott, p_good_bad: 0.1}",
                               "networks.n.loss", "missing parameter 'p_bad_good'"),
    "unknown_loss_model": ("loss: {model: burst}", "networks.n.loss.model",
                           "unknown loss model 'burst'", "bernoulli, gilbert_elliott"),
    "loss_probability": ("loss: {model: bernoulli, p: 1.5}", "networks.n.loss.p", "[0, 1]"),
    "unknown_network_parameter": ("jitter_s: 0.1", "networks.n.jitter_s",
                                  "unknown parameter of network 'constant'", "delay_s, loss"),
}


@pytest.mark.parametrize("case", sorted(MESSAGES))
def test_messages_name_the_field_and_the_accepted_names(tmp_path, case):
    """Before: ``loss.is-instance[LossModel]`` and ``GilbertElliottLoss.__init__()
    got an unexpected keyword argument``."""
    extra, field, *words = MESSAGES[case]
    path = write(tmp_path, HEAD + "networks:\n  n:\n    model: constant\n    delay_s: 0.1\n    "
                 + extra + "\n" + CARTS)
    issues = refused(path)
    expect(issues, 7, field, *words)
    for i in issues:
        assert "__init__" not in str(i) and "is-instance" not in str(i), i


def test_a_missing_network_parameter_is_named(tmp_path):
    path = write(tmp_path, HEAD + "networks:\n  n:\n    model: gaussian\n    mean_s: 0.2\n"
                 + CARTS)
    expect(refused(path), 4, "networks.n", "missing parameter 'std_s' of network 'gaussian'")


def test_an_unknown_execution_time_parameter_is_named(tmp_path):
    path = write(tmp_path, HEAD + CARTS + "  controller_exec_time: {model: constant, time: 1}\n")
    expect(refused(path), 5, "setup.controller_exec_time",
           "time: unknown parameter of execution-time model 'constant'; known: time_s")


def test_networks_as_a_list_is_a_message_at_its_line(tmp_path):
    """Before: AttributeError: 'list' object has no attribute 'items'."""
    path = write(tmp_path, HEAD + "networks:\n  - uwb\n  - radio\n" + CARTS
                 + "  sensor_network: uwb\n")
    expect(refused(path), 3, "networks", "valid dictionary")


def test_an_override_into_a_list_is_a_message_at_its_line(tmp_path):
    path = write(tmp_path, HEAD + "networks: [uwb]\n" + CARTS)
    with pytest.raises(ExperimentError) as err:
        validate(path, {("networks", "uwb", "mean_s"): 0.1})
    expect(err.value.issues, 3, "networks.uwb.mean_s", "cannot set")


# -- YAML loading -------------------------------------------------------------------------------

BOMB = ("a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]\n"
        + "".join(f"a{n}: &a{n} [{', '.join([f'*a{n - 1}'] * 10)}]\n" for n in range(1, 10)))

YAMLS = {
    "alias_bomb": (BOMB, 4, "a3", "aliases expand to more than 10000 values"),
    "recursive_alias": (HEAD + "x: &x [1, *x]\n", 3, "x.1", "contains itself"),
    "duplicate_key": (HEAD + "duration_s: 20\n" + CARTS, 3, "duration_s",
                      "duplicate key (first at line 2)"),
    "duplicate_nested_key": (HEAD + CARTS + "  controller: dpc\n  controller: robust_dpc\n", 6,
                             "setup.controller", "duplicate key (first at line 5)"),
    # YAML 1.1 (PyYAML) reads these otherwise than YAML 1.2: 0240 was a 160 mm start
    "octal": (HEAD + CARTS + "  x0_deviation: [0, 0, 0, 0, 0240, 0, -0240, 0]\n", 5,
              "setup.x0_deviation.4", "0240 reads as 160 (octal: a leading zero)"),
    "octal_seed": ("name: t\nseed: 010\nduration_s: 1\n" + CARTS, 2, "seed",
                   "010 reads as 8"),
    "base_60": ("name: t\nduration_s: 1:30\n" + CARTS, 2, "duration_s",
                "1:30 reads as 90 (base 60: colons)"),
    "yaml11_bool": (HEAD + CARTS + "  measurement_noise: on\n", 5, "setup.measurement_noise",
                    "on reads as True in YAML 1.1"),
    "unknown_tag": ("name: !foo t\nduration_s: 1\n" + CARTS, 1, "name", "tag !foo"),
    "python_tag": ("name: !!python/name:os.system t\nduration_s: 1\n" + CARTS, 1, "name",
                   "tag !!python/name:os.system is not allowed"),
    "python_object_mapping": (HEAD + "setup: !!python/object:dict {kind: dpc_carts}\n", 3,
                              "setup", "tag !!python/object:dict"),
    "set_tag": (HEAD + "networks: !!set {a, b}\n" + CARTS, 3, "networks", "tag !!set"),
    "merge_key": (HEAD + "base: &b {kind: dpc_carts}\nsetup:\n  <<: *b\n", 5, "setup",
                  "merge keys (<<) are not expanded"),
    "complex_key": (HEAD + "? [a, b]\n: 1\n" + CARTS, 3, "(top level)", "plain scalar"),
    "bad_timestamp": ("name: 2021-13-45\nduration_s: 1\n" + CARTS, 1, "name",
                      "not a valid !!timestamp"),
    "bad_int": (HEAD + CARTS + "  horizon: !!int ten\n", 5, "setup.horizon", "not a valid !!int"),
    # a key or an item given by an alias is where the alias is written (line 5), not
    # at its anchor (line 1), where the value it repeats is
    "alias_key": ("name: &k bogus_key\nduration_s: 10\n" + CARTS + "  *k : 3\n", 5,
                  "setup.bogus_key", "unknown key"),
    "alias_duplicate_key": ("name: &k duration_s\nduration_s: 10\n" + CARTS
                            + "*k : 20\n", 5, "duration_s", "duplicate key (first at line 2)"),
    "alias_item": ("name: &t text\nduration_s: 10\nx: &n 1\n" + CARTS
                   + "  x0_deviation: [0, 0, 0, 0, *n, 0, -240, *t]\n", 6,
                   "setup.x0_deviation.7", "number"),
}


@pytest.mark.parametrize("case", sorted(YAMLS))
def test_yaml_that_a_loader_would_misread_is_refused_at_its_line(tmp_path, case):
    """Before: the alias bomb hung while memory grew; a duplicate key silently
    won; a tag was a ConstructorError traceback."""
    text, line, field, words = YAMLS[case]
    expect(refused(write(tmp_path, text)), line, field, words)


def test_a_binary_or_non_utf8_file_is_refused_naming_the_file(tmp_path, capsys):
    for name, content, words in (("latin1.yaml", "name: caf\xe9\n".encode("latin-1"),
                                  "not a UTF-8 text file"),
                                 ("image.yaml", b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR",
                                  "not a UTF-8 text file"),
                                 ("nul.yaml", b"name: t\x00\nduration_s: 1\n",
                                  "not a YAML text file")):
        path = write(tmp_path, content, name)
        issues = refused(path)
        assert words in issues[0].message and issues[0].field == "(file)", issues
        assert main(["validate", str(path)]) == 1
        assert str(path) in capsys.readouterr().err


def test_a_missing_file_is_an_experiment_error_naming_it(tmp_path):
    path = tmp_path / "none.yaml"
    issues = refused(path)
    assert issues[0].field == "(file)" and "cannot read" in issues[0].message


def test_sweep_files_go_through_the_same_loader(tmp_path):
    """netsim/sweeps/loading.py reads with netsim.experiments.load_yaml: a
    duplicate key or a tag in a sweep file is refused at its line too."""
    base = ROOT / "experiments" / "thesis" / "6_4_tube_dpc.yaml"
    sweep = f"name: s\nbase: {base}\nseed: 1\nreplicates: 2\nreplicates: 3\n"
    expect(refused(write(tmp_path, sweep, "sweep.yaml"), load_sweep), 5, "replicates",
           "duplicate key")
    sweep = f"name: !!python/name:os.system s\nbase: {base}\nseed: 1\nreplicates: 2\n"
    expect(refused(write(tmp_path, sweep, "sweep.yaml"), load_sweep), 1, "name", "tag")
    sweep = f"name: s\nbase: {base}\nseed: 1\nreplicates: 2\n" + BOMB
    expect(refused(write(tmp_path, sweep, "sweep.yaml"), load_sweep), 8, "a3", "aliases expand")


def test_plain_yaml_still_loads_with_its_marks(tmp_path):
    """Anchors within the budget, explicit standard tags and timestamps load."""
    data, marks = load_yaml(write(tmp_path, "a: &x [1, 2]\nb: *x\nc: !!str 5\nd: 2021-01-01\n"
                                  "e: ~\n"))
    assert data["a"] == data["b"] == [1, 2] and data["c"] == "5" and data["e"] is None
    assert str(data["d"]) == "2021-01-01" and marks[("b",)] == (2, 1)


def test_every_netsim_error_here_is_also_the_builtin_callers_expect():
    """The new refusals keep the exception types existing callers catch."""
    assert issubclass(ExperimentError, (NetsimError, ValueError))
    assert issubclass(SchedulingError, ValueError) and issubclass(SimulationError, RuntimeError)


@pytest.mark.parametrize("line,field,text,words", [
    # 2^70 replicates used to hang the expansion
    (4, "replicates", "replicates: 1180591620717411303424\n", ("less than or equal to 1000000",)),
    (4, "replicates", "replicates: .inf\n", ("finite",)),
    (4, "replicates", "replicates: true\n", ("boolean",)),
    (5, "timeout_s", "replicates: 2\ntimeout_s: .nan\n", ("finite",)),
    (7, "parameters.setup.control_offset_s.range.stop",
     "replicates: 2\nparameters:\n  setup.control_offset_s:\n"
     "    range: {start: 0, stop: .inf, num: 3}\n",
     ("finite",)),
    # 1000 replicates x a grid of 2000: more runs than a sweep may ask for, refused
    # before anything is expanded
    (1, "(top level)", "replicates: 1000\nparameters:\n  setup.control_offset_s:\n"
     "    range: {start: 0, stop: 0.1, num: 2000}\n", ("2000000 runs", "1000000")),
    # a parameter inside another: the whole list set after its element undid it, and
    # the summary listed element values no run had (an audit, 2026-12-24)
    (6, "parameters.setup.x0_deviation",
     "parameters:\n  setup.x0_deviation.4: {values: [100, 200]}\n"
     "  setup.x0_deviation: {values: [[0, 0, 0, 0, 240, 0, -240, 0]]}\n",
     ("overlaps parameters.setup.x0_deviation.4", "overwrite")),
])
def test_sweep_numbers_are_finite_and_bounded(tmp_path, line, field, text, words):
    base = ROOT / "experiments" / "thesis" / "6_1_nominal_dpc.yaml"
    sweep = f"name: s\nbase: {base}\nseed: 1\n" + text
    expect(refused(write(tmp_path, sweep, "sweep.yaml"), load_sweep), line, field, *words)


def test_validate_checks_sweep_files_as_sweeps(tmp_path, capsys):
    """``netsim validate`` on a sweep file validates it as a sweep (it used to
    report the sweep's keys as unknown experiment fields)."""
    good = ROOT / "experiments" / "sweeps" / "robust_stress.yaml"
    assert main(["validate", str(good)]) == 0
    # 5 variants x 200 replicates
    assert "ok (sweep 'tube DPC stress runs', 1000 runs)" in capsys.readouterr().out
    base = ROOT / "experiments" / "thesis" / "6_1_nominal_dpc.yaml"
    bad = write(tmp_path, f"name: s\nbase: {base}\nseed: 1\nreplicates: .inf\n", "sweep.yaml")
    assert main(["validate", str(bad)]) == 1
    assert f"{bad}:4:1: replicates: Input should be a finite number" in capsys.readouterr().err


def test_an_empty_key_is_named_as_written(tmp_path):
    """A key "" was reported as '(top level): unknown key'."""
    path = write(tmp_path, 'name: t\n"": 1\n' + "duration_s: 1\n" + CARTS)
    expect(refused(path), 2, '""', "unknown key")


def test_a_flat_disturbance_set_is_named_as_w():
    """cal_e_shape of 1e-9 mm leaves W (the neighbours' coupling over their
    calE) flat to the facet search's tolerance; the message said so, but of a
    zonotope in general: it now says W, and how flat (2 of 4 directions)."""
    from dpc.mpc import sets, tubes

    flat = sets.Zonotope(np.zeros(4), np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]]))
    with pytest.raises(ConfigurationError, match=r"^W has an empty interior \(the zonotope "
                       r"is flat: its generators span 2 of its 4 dimensions\)$"):
        tubes.minimal_rpi(0.5 * np.eye(4), flat, 0.1)


E61 = str(ROOT / "experiments/thesis/6_1_nominal_dpc.yaml")
CHAIN5 = str(ROOT / "experiments/agents/chain_5.yaml")
#: Valid files whose design cannot be built (the validate-against-run audit
#: found each ending with exit 1, "invalid input", but without a line, or
#: with an internal error from ``netsim design``): (file, --set, the words
#: of the reason). Each is a design that cannot be carried out: exit 3.
UNBUILDABLE = {
    # calE of 1e-12 mm: W's generators (|A_ij| 1e-12 at most) are all below
    # the 1e-10 the facet enumeration resolves
    "tiny_cal_e": (E61, "setup.design.cal_e_shape=[1e-12, 1e-12, 1e-12, 1e-12]",
                   ["agents 1, 2:", "too small for the set computations",
                    "span 0 of its 4 state directions", "design.cal_e_shape"]),
    # a spring of 1e300 N/m: e^{A tau} overflows (it said "DPC here assumes B_ij = 0")
    "huge_spring": (E61, "setup.case.spring.k_el=1e300",
                    ["not finite numbers", "A 64 of 64", "B 32 of 32", "overflow"]),
    # five carts in one row: every spring along x, so W has no y extent (2 of 4)
    "one_row_grid": (CHAIN5, "setup.graph={kind: grid, agents: 5, rows: 1}",
                     ["agents 1, 2, 3, 4, 5:", "spans 2 of its 4 state directions",
                      "grid of 2 rows or more"]),
}


@pytest.mark.parametrize("case", sorted(UNBUILDABLE))
def test_a_design_that_cannot_be_built_stops_with_exit_3_and_its_reason(tmp_path, capsys,
                                                                         case):
    """``run`` and ``design`` both stop with exit 3 (EXIT_CANNOT_RUN), the
    file named, the reason given, no traceback; ``design`` prints its report
    (an agent without a tube says so) before the verdict."""
    file, override, words = UNBUILDABLE[case]
    with no_hang(120):
        assert main(["run", file, "--out", str(tmp_path / "out"), "--quiet",
                     "--set", "duration_s=1", "--set", override]) == 3
    err = capsys.readouterr().err
    assert err.startswith(f"{file}: cannot run: "), err
    for w in words:
        assert w in err, (w, err)
    assert "Traceback" not in err and "internal error" not in err
    assert not (tmp_path / "out").exists()      # nothing written
    with no_hang(120):
        assert main(["design", file, "--set", override]) == 3
    out, err = capsys.readouterr()
    assert "internal error" not in err and "Traceback" not in err, err
    if case != "huge_spring":                   # (no model: no report)
        assert "INFEASIBLE:" in out and "no tube: its design stopped" in out, out


def test_a_start_outside_the_state_bounds_is_named(tmp_path, capsys):
    """x(0) 1e12 mm or 1e300 mm/s out: the first QP of Algorithm 4.1 was
    infeasible with a garbled reason (1e12), or "solved" numerically and the
    references then "had not reached the terminal sets within N = 100"
    (1e300, in a velocity). Both now name the coordinate and its bound."""
    for x0, words in (("[0, 0, 0, 0, 1e12, 0, -1e12, 0]",
                       "agent 2's x [mm] is 1e+12, beyond its bound 1000 by 1e+12"),
                      ("[0, 0, 0, 0, 0, 1e300, 0, 0]",
                       "agent 2's vx [mm/s] is 1e+300, beyond its bound 80 by 1e+300"),
                      ("[0, 0, 0, 0, 240, 0, -240, 81]",     # (just over: 80 mm/s)
                       "agent 2's vy [mm/s] is 81, beyond its bound 80 by 1")):
        with no_hang(120):
            assert main(["run", E61, "--out", str(tmp_path / "out"), "--quiet", "--set",
                         f"setup.x0_deviation={x0}"]) == 3
        err = capsys.readouterr().err
        assert err == (f"{E61}: cannot run: Algorithm 4.1: x(0) is outside the state bounds X "
                       f"(design.x_max): {words}\n"), err


def test_an_elastic_lp_highs_cannot_solve_says_how_far_is_unknown(monkeypatch):
    """Where HiGHS does not solve the elastic LP that measures how far
    outside the feasible region x(0) is (a start of 1e12 mm, past the bounds
    check), the message said "moves the elastic LP did not solve (...) by
    nan"; it now says the amount is unknown, and why."""
    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc import references
    from dpc.mpc.design import DesignError, cached_design

    d = cached_design(carts_model(), THESIS_SETTINGS)
    monkeypatch.setattr(references, "start_outside_bounds", lambda *_: None)
    with pytest.raises(DesignError) as info:
        references.algorithm_4_1(d, np.array([0, 0, 0, 0, 1e12, 0, -1e12, 0.0]))
    msg = str(info.value)
    assert "x(0) is outside the feasible region; how far could not be computed: the " \
           "elastic LP (HiGHS) did not solve" in msg, msg
    assert "the state's largest entry is 1e+12" in msg
    assert "nan" not in msg and "moves" not in msg, msg
