"""Issue 22 §4: identify.py recovers the release speed, the table friction and
the servo stiffness from a run log and a capture (synthetic: the model with
known parameters, capture noise and lost frames), and predict.py uses the overlay."""
import json

import numpy as np
import pytest

import identify
import predict
from perseus import maneuver as man
from perseus import trajectory as trj
from perseus.dynamics.params import with_values
from perseus.dynamics.synth import simulated_run

TRUTH = {"servo.kp_nm_per_rad": 18.0, "table.air_bearing_friction_n": 0.02}


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("ident")
    traj = man.generate(man.preset("push"))
    res, log, cap = simulated_run(traj, "rail", 10.0, str(d), noise_m=0.0005, noise_deg=0.1, drop=0.05,
                                  params=with_values(TRUTH), seed=7)
    return res, log, cap, d, traj


def test_recovers_the_parameters_within_5_percent(run, capsys):
    res, log, cap, d, _ = run
    overlay = d / "fit.json"
    assert identify.main([log, cap, "-o", str(overlay), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["friction_n"] == pytest.approx(TRUTH["table.air_bearing_friction_n"], rel=0.05)
    assert fit["stiffness_nm_per_rad"] == pytest.approx(TRUTH["servo.kp_nm_per_rad"], rel=0.05)
    # the release speed: the system's speed when the tip left the rail
    speed = np.hypot(*np.gradient(res.com[:, :2], res.t, axis=0).T)
    truth = float(np.interp(res.contact_lost_s, res.t, speed))
    assert fit["release_speed_m_s"] == pytest.approx(truth, rel=0.05)
    assert fit["coast"]["residual_rms_m"] < 0.002 and fit["joint_residual_rms_counts"] < 1.0
    ov = json.loads(overlay.read_text())
    assert ov["values"]["servo.kp_nm_per_rad"] == pytest.approx(fit["stiffness_nm_per_rad"])
    assert ov["residuals"]["coast_rms_m"] == pytest.approx(fit["coast"]["residual_rms_m"])


def test_predict_uses_the_overlay(run, capsys, tmp_path):
    _, _, _, d, traj = run
    f = tmp_path / "push.ptj"
    f.write_text(trj.write_ptrj(traj))
    ov = tmp_path / "ov.json"
    ov.write_text(json.dumps({"schema": "perseus-dynamics-overlay/1",
                              "values": {"servo.kp_nm_per_rad": 18.0}}))
    assert predict.main([str(f), "--scenario", "free", "--coast", "0", "--params", str(ov)]) == 0
    assert "servo: PD 18 N m/rad" in capsys.readouterr().out
    ov.write_text(json.dumps({"schema": "perseus-dynamics-overlay/1", "values": {"servo.nothing": 1}}))
    assert predict.main([str(f), "--scenario", "free", "--coast", "0", "--params", str(ov)]) == 2
    assert "names a number params.json does not have" in capsys.readouterr().err
    ov.write_text("{}")
    assert predict.main([str(f), "--scenario", "free", "--coast", "0", "--params", str(ov)]) == 2
    assert "not a parameter overlay" in capsys.readouterr().err


def test_bad_input(run, capsys, tmp_path):
    _, log, cap, _, _ = run
    assert identify.main([log, log]) == 2
    assert "identify.py: error:" in capsys.readouterr().err
    assert identify.main([cap, cap]) == 2
    assert "not a PERSEUS run log" in capsys.readouterr().err


def test_sync_mark_aligns_the_fit(run, capsys):
    _, log, cap, _, _ = run
    # simulated_run's capture starts 1.5 s before the run: log 0.0 s = capture 1.5 s
    assert identify.main([log, cap, "--sync", "0.0=1.5", "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert fit["capture_start_s"] == 1.5 and not any("onset" in n for n in fit["notes"])
    assert fit["friction_n"] == pytest.approx(TRUTH["table.air_bearing_friction_n"], rel=0.05)
