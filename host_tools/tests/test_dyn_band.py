"""Issue 22 §3: every number says whether it is measured, from the thesis or
assumed; the assumed ones have ranges, and predict.py --band shows the band."""
import json

import pytest

import predict
from perseus import maneuver as man
from perseus import trajectory as trj
from perseus.errors import FileFormatError
from perseus.dynamics import params as dparams
from perseus.dynamics.band import band_summary, run_band
from perseus.dynamics.runlog import write_runlog
from perseus.dynamics.simulate import Drive


def test_every_number_has_a_kind_and_assumed_ones_a_range():
    p = dparams.load_params()
    raw = json.load(open(dparams.DEFAULT_PATH))

    def walk(node, path):
        if isinstance(node, dict) and "value" in node:
            assert p.kind(path) in dparams.KINDS, path
            if p.kind(path) == "assumed":
                lo, hi = p.range(path)
                assert lo <= node["value"] <= hi and lo < hi, path
        elif isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else k)
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{path}.{i}")
    walk({k: v for k, v in raw.items() if k not in ("schema", "about", "conventions")}, "")
    assumed = {a[0] for a in p.assumed()}
    assert {"servo.kp_nm_per_rad", "servo.kd_nms_per_rad", "servo.armature_kgm2", "gripper.friction_mu",
            "gripper.release_deg", "table.air_bearing_friction_n"} <= assumed
    assert p.kind("base.mass_kg") == "thesis" and p.kind("servo.stall_torque_nm") == "datasheet"
    # the reading of the position gains (about 12 N m/rad) lies inside the stiffness range
    lo, hi = p.range("servo.kp_nm_per_rad")
    assert lo <= 12 <= hi


def test_a_number_without_kind_or_range_is_refused(tmp_path):
    raw = json.load(open(dparams.DEFAULT_PATH))
    del raw["servo"]["kp_nm_per_rad"]["range"]
    f = tmp_path / "p.json"
    f.write_text(json.dumps(raw))
    with pytest.raises(FileFormatError, match="servo.kp_nm_per_rad: an assumed number needs a 'range'"):
        dparams.load_params(str(f))
    raw = json.load(open(dparams.DEFAULT_PATH))
    del raw["base"]["mass_kg"]["kind"]
    f.write_text(json.dumps(raw))
    with pytest.raises(FileFormatError, match="base.mass_kg: 'kind' must be one of"):
        dparams.load_params(str(f))


def test_band_over_the_assumed_numbers():
    drive = Drive.from_trajectory(man.generate(man.preset("push")))
    b = run_band(drive, "rail", 1.0, n=6)
    assert b["runs"] == 6 and len(b["parameters"]) >= 8
    assert "table.static_fss_friction_mu" not in {a[0] for a in b["parameters"]}   # acts only on a static FSS
    for key, (nom, lo, hi) in b["band"].items():
        assert lo <= nom <= hi, key
    nom, lo, hi = b["band"]["v1_dist_m"]
    assert hi - lo > 0.005                 # the guesses move the figure
    assert set(b["sensitivity"]["v1_dist_m"]) == {a[0] for a in b["parameters"]}
    assert all(-1 <= r <= 1 for r in b["sensitivity"]["v1_rot_deg"].values())


def test_predict_band_cli_and_make_sim_summary(tmp_path, capsys):
    f = tmp_path / "push.ptj"
    traj = man.generate(man.preset("push"))
    f.write_text(trj.write_ptrj(traj))
    assert predict.main([str(f), "--scenario", "free", "--coast", "0.2", "--band", "4", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["band"]["runs"] == 4 and set(d["band"]["band"]["v1_dy_m"]) == {"nominal", "low", "high"}
    assert predict.main([str(f), "--scenario", "toro", "--band", "4"]) == 2
    assert "--band" in capsys.readouterr().err
    # make sim's summary addition, from a device log
    import numpy as np
    t = np.arange(0, 2001, 10.0)
    goal = traj.commanded(t)
    log = tmp_path / "R00001.CSV"
    write_runlog(str(log), t, goal, goal)
    text = band_summary(str(log), "rail", coast_s=0.5, n=4)
    assert text.startswith(", FSS (rail) band over 4 runs: ΔY ") and "rotation" in text and "[" in text
    assert "failed" in band_summary(str(tmp_path / "none.csv"), n=4)
