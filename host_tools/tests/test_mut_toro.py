"""The thesis' TORO computation (perseus.dynamics.toro) on what `make mutants`
found untested (docs/testing.md): the variants report's coast columns are the
CoM's displacement over the coast."""
import numpy as np

from perseus.dynamics import toro


def _row(report, name):
    line = [ln for ln in report.splitlines() if ln.startswith(name)]
    assert len(line) == 1, report
    return [float(x) for x in line[0][52:].split()]


def test_variants_report_coast_columns_are_the_coms_displacement():
    """cCoM dX / cCoM dY of the reproduction row are com(end) - com(start) of the coast."""
    report = toro.variants_report()
    name = "reproduction: half rates, no torques, coast reset"
    got = _row(report, name)
    model, ph = toro.run_toro(None, toro.ToroOptions())
    _, _, q2, _ = ph[1]
    c = model.com(q2[-1]) - model.com(q2[0])
    assert abs(c[0] - 0.168) < 0.002                  # Table 7's coast CoM dX
    assert got[2] == float("%.4f" % c[0])
    assert got[4] == float("%.4f" % c[1])
    assert got[2:5] == [0.1684, -0.0079, -0.0224]
