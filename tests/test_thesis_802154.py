"""Issue 14: thesis 6.3 with the UWB measurements carried by 802.15.4
(experiments/thesis/6_3_dpc_over_802154.yaml) instead of the measured
206.2 / 41.4 ms: the delays are the MAC's, which the standard's constants
bound by hand.

2.4 GHz PHY, 250 kbit/s: a 192-bit measurement plus the 48-bit PHY header
is on the air (48 + 192) / 250e3 = 0.96 ms. Unslotted CSMA/CA: each
backoff waits 0 .. 2**BE - 1 periods of 320 us, then a CCA of 128 us; BE
goes 3, 4, 5, 5, 5 over the at most macMaxCSMABackoffs + 1 = 5 CCAs of
one channel access, so one access takes at most
(7 + 15 + 31 + 31 + 31) x 320 us + 5 x 128 us = 37.44 ms. A frame is
delivered when its last bit has left; without an ACK the sender waits
macAckWaitDuration = 864 us after its frame and starts again, at most
macMaxFrameRetries = 3 times. So a delivered measurement took between
128 us + 0.96 ms = 1.088 ms (no backoff, idle channel) and
4 x (37.44 + 0.96) + 3 x 0.864 = 156.192 ms, and exactly
sum(slots x 320 us + 128 us) over its backoffs + its transmissions x 0.96 ms
+ its failed transmissions x 0.864 ms.
"""
from collections import defaultdict
from pathlib import Path

import pytest

from netsim.cli import main
from netsim.experiments import ExperimentError, validate
from netsim.experiments.runner import run_experiment
from netsim.logs.reader import read_log

ROOT = Path(__file__).resolve().parents[1]
FILE = ROOT / "experiments" / "thesis" / "6_3_dpc_over_802154.yaml"
PIPELINE = ROOT / "experiments" / "thesis" / "6_3_dpc_over_802154_pipeline.yaml"
PERIOD_S, CCA_S, AIRTIME_S, ACK_WAIT_S = 320e-6, 128e-6, (48 + 192) / 250e3, 864e-6
ACCESS_MAX_S = sum(2 ** be - 1 for be in (3, 4, 5, 5, 5)) * PERIOD_S + 5 * CCA_S
DELAY_MIN_S = CCA_S + AIRTIME_S
DELAY_MAX_S = 4 * (ACCESS_MAX_S + AIRTIME_S) + 3 * ACK_WAIT_S


def test_the_bounds_by_hand():
    assert AIRTIME_S == pytest.approx(0.96e-3)
    assert ACCESS_MAX_S == pytest.approx(37.44e-3)
    assert (DELAY_MIN_S, DELAY_MAX_S) == pytest.approx((1.088e-3, 156.192e-3))


@pytest.mark.parametrize("path", [FILE, PIPELINE])
def test_the_files_validate(path, capsys):
    exp, _, params = validate(path)
    assert exp.networks["uwb"]["model"] == "zigbee" and params.tag_nodes
    assert main(["validate", str(path)]) == 0
    assert "ok" in capsys.readouterr().out


def frames(log):
    """Per measurement: its sender, send time, delivery delay (None if not
    delivered), and its transmissions and its sender's backoffs until then (a
    frame whose ACK was lost is sent again, a duplicate the receiver drops)."""
    out, backoffs = {}, defaultdict(list)
    for topic, _, m in read_log(log):
        if topic == "/net/uwb/backoff":
            backoffs[m["src"]].append(m)
        elif topic == "/net/uwb/packets":
            f = out.setdefault(m["seq"], {"tx_s": [], "delay_s": None})
            if m["kind"] == "sent":
                f.update(src=m["src"], sent_s=m["t_s"])
            elif m["kind"] == "tx_start":
                f["tx_s"].append(m["t_s"])
            elif m["kind"] == "delivered":
                f["delay_s"] = m["delay_s"]
    for f in out.values():    # one measurement of a tag in flight at a time (5 Hz)
        end = f["sent_s"] + (f["delay_s"] if f["delay_s"] is not None else DELAY_MAX_S)
        f["backoffs"] = [b for b in backoffs[f["src"]] if f["sent_s"] <= b["t_s"] < end]
        f["tx"] = sum(t < end for t in f["tx_s"])
    return out


def test_the_measurements_take_what_the_mac_allows(tmp_path):
    run_experiment(FILE, tmp_path / "run", overrides={("duration_s",): 10.0,
                                                     ("outputs", "figures"): False},
                   progress=False)
    sent = frames(tmp_path / "run" / "run.mcap")
    assert len(sent) == 2 * 50       # two tags, every 0.2 s for 10 s
    done = [f for f in sent.values() if f["delay_s"] is not None]
    assert len(done) >= len(sent) - 2          # only the last two may be in flight
    for f in done:
        assert DELAY_MIN_S - 1e-9 <= f["delay_s"] <= DELAY_MAX_S
        access = sum(b["slots"] * PERIOD_S + CCA_S for b in f["backoffs"])
        assert f["delay_s"] == pytest.approx(
            access + f["tx"] * AIRTIME_S + (f["tx"] - 1) * ACK_WAIT_S, abs=1e-9)
        assert all(0 <= b["slots"] < 2 ** b["be"] for b in f["backoffs"])
    # the tags sample at the same instants: some accesses find the channel busy,
    # and some frames are sent again
    assert any(b["nb"] > 0 for f in done for b in f["backoffs"])
    assert any(f["tx"] > 1 for f in done) or any(len(f["tx_s"]) > 1 for f in done)


def test_a_position_read_from_a_missing_plant_is_located(tmp_path):
    text = FILE.read_text().replace("tag2: {plant: carts,", "tag2: {plant: cart,")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if "plant: cart," in s)
    with pytest.raises(ExperimentError) as err:
        run_experiment(bad, tmp_path / "out", overrides={("duration_s",): 0.5},
                       progress=False)
    (issue,) = err.value.issues
    assert issue.line == line and issue.field == "networks.uwb.positions.tag2.plant"
    assert "no component 'cart'" in issue.message
