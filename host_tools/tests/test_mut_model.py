"""The MuJoCo model (perseus.dynamics.model) on what `make mutants` found
untested (docs/testing.md): the scenario named at run time (a string read from
the command line, not the module's own constant) builds its rail."""
import mujoco
import pytest

from perseus.dynamics import model


def test_a_rail_scenario_named_at_run_time_has_its_rail():
    name = "".join(["ra", "il"])                  # an equal string, not the same object
    m = model.build_model(name, [0.0, 90.0, 0.0])
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "rail") >= 0
    free = model.build_model("".join(["fr", "ee"]), [0.0, 90.0, 0.0])
    assert mujoco.mj_name2id(free, mujoco.mjtObj.mjOBJ_GEOM, "rail") == -1


def test_an_unknown_scenario_is_refused_naming_the_known_ones():
    """build_mjcf raises ValueError with the formatted message for a scenario it does not know."""
    import pytest
    with pytest.raises(ValueError) as e:
        model.build_mjcf("orbit", [0.0, 90.0, 0.0])
    assert str(e.value) == "unknown scenario 'orbit' (expected one of free, rail, static-fss, floating-fss)"


def test_the_free_scenarios_end_mass_sits_half_its_side_beyond_the_tip():
    """The end mass's centre is on the last link's line, side/2 past the tip site."""
    from perseus.dynamics.params import load_params
    p = load_params()
    m = model.build_model("free", [0.0, 0.0, 0.0], p)
    last = p.arm.links[-1]
    want = last.length_m + p.end_mass.side_m / 2
    assert list(m.body("end_mass").pos) == [0.0, pytest.approx(want, abs=1e-12), 0.0]
    assert m.site("tip").pos[1] == pytest.approx(last.length_m, abs=1e-12)
