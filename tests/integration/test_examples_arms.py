"""The composition examples (examples/trajectory_source.py, examples/two_arms.py) run and
track."""

import runpy
from pathlib import Path

import numpy as np

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def _load(name):
    return runpy.run_path(str(EXAMPLES / name), run_name="example")


def _rms(x):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=0))


def test_trajectory_source_example_tracks_the_spline():
    t, q, qd = _load("trajectory_source.py")["run"]()
    assert t[-1] > 5.9  # ran the whole 6 s spline
    late = t >= 2.0
    # Standing still would leave an RMS error equal to the motion's RMS about its start;
    # after the 2 s in which the network learns gravity (the rms_late window) the
    # error must be 20 times smaller than that on every joint.
    motion = _rms(qd[late] - qd[0])
    assert np.all(_rms(qd[late] - q[late]) < motion / 20)


def test_two_arms_example_tracks_with_both_controllers():
    runs = _load("two_arms.py")["run"](duration=6.0)
    assert sorted(runs) == ["left", "right"]
    for name, (t, q, qd) in runs.items():
        assert q.shape[1] == {"left": 2, "right": 3}[name]
        late = t >= 2.0
        # Each reference is a sinusoid of amplitude A about 0, whose RMS is A / sqrt(2);
        # each arm must track 20 times better than standing still.
        amplitude = {"left": 0.1, "right": 0.15}[name]
        assert np.all(_rms(qd[late] - q[late]) < amplitude / np.sqrt(2) / 20)
