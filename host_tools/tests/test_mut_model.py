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
