"""The documented example (docs/api.md) and the CLI that runs it."""
import numpy as np

from netsim.cli import main
from netsim.examples import servo_can


def test_servo_over_can_tracks_and_interference_hurts():
    quiet = servo_can.run(duration_s=2.0, interference=False)
    loaded = servo_can.run(duration_s=2.0, interference=True)
    # 10 ms sampling: 200 samples in 2 s
    assert len(quiet.times_s) == len(loaded.times_s) == 200
    # Without interference the sensor frame (32 + 47 bits at 125 kbit/s) is
    # the only delay: 0.632 ms, always.
    assert np.allclose(quiet.sensor_delays_s, 79 / 125_000)
    # The servo follows the square wave: near the reference at the end of each half period.
    for res in (quiet, loaded):
        for t_end in (0.49, 0.99, 1.49, 1.99):
            i = int(np.argmin(np.abs(res.times_s - t_end)))
            assert abs(res.angle[i] - res.reference[i]) < 0.02
    # Interference: longer, variable delays, a busier bus, worse tracking.
    assert loaded.sensor_delays_s.max() > 5 * quiet.sensor_delays_s.max()
    assert loaded.bus_utilisation > quiet.bus_utilisation + 0.3
    assert loaded.iae > quiet.iae


def test_cli_example_prints_summary(capsys):
    assert main(["example", "servo-can", "--duration", "0.5"]) == 0
    out = capsys.readouterr().out
    assert "servo over CAN: 50 samples" in out
