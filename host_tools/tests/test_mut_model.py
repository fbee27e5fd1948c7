"""The MuJoCo model (perseus.dynamics.model) on what `make mutants` found
untested (docs/testing.md): the scenario named at run time (a string read from
the command line, not the module's own constant) builds its rail."""
import mujoco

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
