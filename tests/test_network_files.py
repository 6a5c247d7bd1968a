"""Issue 14: every new network has an experiment-file registry entry, validated
like the others (type hints read as file values, the model's own checks,
errors at the file's line)."""
import pytest

from netsim.experiments import ExperimentError, validate

HEAD = "name: t\nduration_s: 10\nnetworks:\n"
CARTS = "setup:\n  kind: dpc_carts\n"

GOOD = {
    "csma_cd": "{model: csma_cd, rate_bps: 80000, min_frame_bits: 80, retry_limit: 15}",
    "round_robin": "{model: round_robin, rate_bps: 1.0e6, nodes: [a, b], min_frame_bits: 64}",
    "fdma": "{model: fdma, rate_bps: 1.0e6, nodes: [a, b], shares: [0.5, 0.5]}",
    "profinet": "{model: profinet, rate_bps: 1.0e8, sync_bits: 1000, nrt_bits: 90000,"
                " links: [[a, b]], irt_schedule: [{port: y, src: a, dst: b, start_s: 1.0e-5,"
                " transmission_s: 2.0e-5}], switch_memory_bits: 64000}",
    "switched_ethernet": "{model: switched_ethernet, rate_bps: 1.0e8, port_memory_bits: 64000,"
                         " switches: {s1: [a, s2], s2: [b]}}",
    "can": "{model: can, rate_bps: 125000, stuffing: worst, extended_id: true}",
    "flexray": "{model: flexray, rate_bps: 1.0e7, slot_bits: 500, schedule: [a, b],"
               " dynamic_schedule: [a, b, a], minislot_bits: 50, idle_bits: 100,"
               " dynamic_ports: [alarm]}",
    "wlan": "{model: wlan, standard: 802.11g, positions: {a: [0, 0], b: [3, 4]},"
            " path_loss: {model: log_distance, exponent: 3.0}, pre_delay_s: {a: 0.001}}",
    "zigbee": "{model: zigbee, positions: {a: [0, 0], b: {plant: carts, state: [4, 6],"
              " scale_m: 0.001, offset_m: [0.35, 0.35]}}}",
}

BAD = {   # spec, field, words in the message
    "csma_cd": ("{model: csma_cd, rate_bps: 80000, min_frame_bits: 0}",
                "networks.n.min_frame_bits", "must be > 0"),
    "fdma": ("{model: fdma, rate_bps: 1.0e6, nodes: [a, b], shares: [0.7, 0.6]}",
             "networks.n.shares", "summing to at most 1"),
    "profinet": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, sync_bits: -5}",
                 "networks.n.sync_bits", ">= 0"),
    "switched_ethernet": ("{model: switched_ethernet, rate_bps: 1.0e6, switch_delay_s: -1}",
                          "networks.n.switch_delay_s", ">= 0"),
    "can": ("{model: can, stuffing: sometimes}", "networks.n.stuffing", "worst"),
    "flexray": ("{model: flexray, rate_bps: 1.0e7, slot_bits: 500, schedule: [a],"
                " minislot_bits: 0}", "networks.n.minislot_bits", ">= 1"),
    "wlan": ("{model: wlan, positions: {a: [0, 0]}, standard: 802.11n}",
             "networks.n.standard", "802.11b"),
    "post_delay": ("{model: ideal, post_delay_s: {b: -0.5}}", "networks.n.post_delay_s",
                   ">= 0"),
    # an IRT row's fields are below the type checks of the file: checked by the model
    "irt_nan": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, irt_schedule: [{port: y,"
                " src: a, dst: b, start_s: .nan, transmission_s: 1.0e-5}]}",
                "networks.n.irt_schedule", "irt_schedule[0].start_s", "finite", "nan"),
    "irt_inf": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, irt_schedule: [{port: y,"
                " src: a, dst: b, start_s: 0, transmission_s: .inf}]}",
                "networks.n.irt_schedule", "irt_schedule[0].transmission_s", "inf"),
    "irt_bool": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, irt_schedule: [{port: y,"
                 " src: a, dst: b, start_s: true, transmission_s: 1.0e-5}]}",
                 "networks.n.irt_schedule", "start_s", "True"),
    "irt_key": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, irt_schedule: [{port: y,"
                " src: a, dst: b, start_s: 0, transmission_s: 1.0e-5, prio: 2}]}",
                "networks.n.irt_schedule", "irt_schedule[0]", "unknown prio"),
    "irt_broadcast": ("{model: profinet, rate_bps: 1.0e8, nrt_bits: 1000, irt_schedule:"
                      " [{port: y, src: a, dst: '*', start_s: 0, transmission_s: 1.0e-5}]}",
                      "networks.n.irt_schedule", "one receiver"),
    # CSMA/CD whose every backoff is the floor: colliders collide for ever (a hang
    # at one instant with a zero window)
    "csma_cd_exponent_0": ("{model: csma_cd, rate_bps: 1.0e6, min_frame_bits: 512,"
                           " max_backoff_exponent: 0, collision_window_s: 0}",
                           "networks.n.max_backoff_exponent", "would collide again forever",
                           "retry_limit"),
    "csma_cd_10g": ("{model: csma_cd, rate_bps: 1.0e10, min_frame_bits: 1}",
                    "networks.n.min_frame_bits", "lie in [2e-06, 2e-06] s"),
    # radio timings and sizes that would divide by zero or be clamped to 0 in use
    "wlan_slot_0": ("{model: wlan, positions: {a: [0, 0]}, slot_s: 0}",
                    "networks.n.slot_s", "> 0"),
    "wlan_difs_negative": ("{model: wlan, positions: {a: [0, 0]}, difs_s: -1}",
                           "networks.n.difs_s", ">= 0"),
    "wlan_mac_header_negative": ("{model: wlan, positions: {a: [0, 0]},"
                                 " mac_header_bits: -100000}",
                                 "networks.n.mac_header_bits", ">= 0"),
    "zigbee_header_negative": ("{model: zigbee, positions: {a: [0, 0]},"
                               " phy_header_bits: -1000000}",
                               "networks.n.phy_header_bits", ">= 0"),
    "zigbee_threshold_huge": ("{model: zigbee, positions: {a: [0, 0]}, threshold_dbm: 1.0e12}",
                              "networks.n.threshold_dbm", "within +-1000 dBm"),
    # a path loss's parameters are checked as a nested component, like a loss model's
    "path_loss_nan": ("{model: zigbee, positions: {a: [0, 0]}, path_loss: {model: log_distance,"
                      " reference_loss_db: .nan}}",
                      "networks.n.path_loss.reference_loss_db", "finite"),
    "path_loss_bool": ("{model: zigbee, positions: {a: [0, 0]}, path_loss: {model: truetime,"
                       " exponent: true}}", "networks.n.path_loss.exponent"),
    "path_loss_typo": ("{model: zigbee, positions: {a: [0, 0]}, path_loss: {model: log_distance,"
                       " exponnent: 3.0}}", "networks.n.path_loss.exponnent"),
    "state_position_key": ("{model: zigbee, positions: {a: [0, 0], b: {plant: carts,"
                           " state: [0, 2], colour: red}}}", "networks.n.positions.b.colour",
                           "Unexpected keyword"),
    "state_position_index": ("{model: zigbee, positions: {a: [0, 0], b: {plant: carts,"
                             " state: [0, -2]}}}", "networks.n.positions.b",
                             "two indices >= 0"),
}


@pytest.mark.parametrize("model", sorted(GOOD))
def test_each_new_network_validates_from_a_file(tmp_path, model):
    path = tmp_path / "ok.yaml"
    path.write_text(HEAD + f"  n: {GOOD[model]}\n" + CARTS)
    exp, _, _ = validate(path)
    assert exp.networks["n"]["model"] == model


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_network_parameters_are_located(tmp_path, case):
    spec, field, *words = BAD[case]
    path = tmp_path / "bad.yaml"
    path.write_text(HEAD + f"  n: {spec}\n" + CARTS)
    with pytest.raises(ExperimentError) as err:
        validate(path)
    found = [i for i in err.value.issues if i.line == 4 and i.field == field
             and all(w in i.message for w in words)]
    assert found, "\n".join(map(str, err.value.issues))
