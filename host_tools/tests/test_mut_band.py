"""The parameter band's text (perseus.dynamics.band) on what `make mutants`
found untested (docs/testing.md): each figure as nominal [low, high]."""
from perseus.dynamics import band


def test_band_text_gives_each_figure_as_nominal_low_high():
    b = {"runs": 24, "seed": 22,
         "band": {"v1_dy_m": (-0.55, -1.384, -0.3), "v1_rot_deg": (0.14, -2.04, 5.26)},
         "sensitivity": {"v1_dist_m": {"servo.kp": 0.81, "table.mu": -0.5}, "v1_rot_deg": {"table.mu": 0.4}}}
    lines = band.band_text(b).splitlines()
    assert lines[0].startswith("band over the assumed parameters (24 Latin-hypercube runs, seed 22;")
    assert lines[1] == "  v1_dy_m     -0.550 m [-1.384, -0.300]"
    assert lines[2] == "  v1_rot_deg  0.1° [-2.0, 5.3]"
    assert lines[4] == "  v1_dist_m   servo.kp +0.81, table.mu -0.50"


def test_a_band_over_only_some_parameters_varies_those():
    import numpy as np
    from perseus import units
    from perseus.dynamics.params import load_params
    from perseus.dynamics.simulate import Drive
    t = np.arange(0, 0.05, 0.001)
    g = np.tile([units.JOINT_ZERO, units.JOINT_ZERO + 100, units.JOINT_ZERO, 2000], (len(t), 1)).astype(float)
    acting = [a[0] for a in load_params().assumed() if "free" in band.ACTS_IN.get(a[0], ("free",))]
    assert len(acting) >= 2
    b = band.run_band(Drive("smooth", t, g, float(t[-1])), "free", 0.05, n=2, only=acting[:1])
    assert [p[0] for p in b["parameters"]] == acting[:1]
