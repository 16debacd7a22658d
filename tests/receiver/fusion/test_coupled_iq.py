"""The coupled modes on IQ: scalar tracking + the TC EKF over the recording's sensor logs."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from replaybench.core.records import Fix, IqBlock
from replaybench.core.sensors import IMU_DTYPE, ODOMETER_DTYPE
from replaybench.pipeline.run import load_run_file, run_spec
from replaybench.receiver.fusion.coupled import CoupledReceiver, sensor_batches
from replaybench.receiver.fusion.tc import build_tc
from replaybench.receiver.scalar import EpochOutput

REPO = Path(__file__).resolve().parents[3]


def test_sensor_batches_are_time_ordered_and_complete():
    imu = np.zeros(4000, IMU_DTYPE)
    imu["t_gps_s"] = 100.0 + np.arange(4000) / 400.0
    odo = np.zeros(10, ODOMETER_DTYPE)
    odo["t_gps_s"] = 100.0 + np.arange(10)
    out = list(sensor_batches({"/imu": imu, "/odometer": odo}))
    firsts = [float(rows["t_gps_s"][0]) for _, rows in out]
    assert firsts == sorted(firsts)
    assert sum(r.size for t, r in out if t == "/imu") == 4000
    assert sum(r.size for t, r in out if t == "/odometer") == 10


def test_coupled_epochs_keep_the_sample_index_of_the_scalar_epoch():
    """The fused epoch output keeps the scalar epoch's receive-instant sample index (and its
    observations), only the fix is the navigator's (the wrapped receiver's epochs are stubbed)."""
    fix = Fix(100.0, np.array([4.0e6, 3.0e6, 3.9e6]), np.zeros(3), 0.0, 0.0, 6, True)
    ep = EpochOutput(100.0, fix, "", [], [], 12_345.25)
    rx = CoupledReceiver(SimpleNamespace(process_block=lambda block: [ep]), build_tc({}, {}))
    (out,) = rx.process_block(IqBlock(np.zeros(1000, np.complex64), 0, 0, 4.0e6))
    assert out.fix.valid and out.sample_index == 12_345.25 and out.observations is ep.observations


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["tc", "tc-ms"])
def test_coupled_modes_on_the_kart(tmp_path, mode):
    spec = load_run_file(REPO / "scenarios" / "open-sky-kart.yaml")
    spec = spec.model_copy(update={"duration_s": 30.0, "receiver": {"mode": mode, "start": "hot"}})
    res = run_spec(spec, tmp_path / mode, keep_recording=False)
    m = res.metrics
    assert m["availability_after_first_fix_pct"] == 100.0
    assert m["hpe_p95_m"] < 3.0 and m["ttff_s"] < 2.0
    assert res.metrics["n_scored"] >= 28
