"""Vehicle files load, carry PX4 parameters, and bad files are refused with a clear error."""

import pytest
import yaml

from fcu_sim.vehicle import available_vehicles, load_vehicle
from learnfly.config import ConfigError
from learnfly.px4 import ParamError, ParamStore


def test_all_vehicles_load_with_their_profiles():
    assert {"antx", "adam0", "antx_2dof"} <= set(available_vehicles())
    antx = load_vehicle("antx")
    assert antx.body.mass == 0.270  # Appendix A
    assert antx.body.c_drag == 0.1  # §2.4
    ch2 = load_vehicle("antx", "ch2")
    assert ch2.body.mass == 0.250 and ch2.px4["MC_PITCH_P"] != antx.px4["MC_PITCH_P"]
    adam = load_vehicle("adam0")
    assert adam.body.mass == 1.4
    rig = load_vehicle("antx_2dof")
    assert rig.body.rig and rig.targets.pitch_bandwidth == 3.0
    # the hover thrust parameter matches the physics (thrust linear in the command)
    for v in (antx, adam):
        assert v.px4["MPC_THR_HOVER"] == pytest.approx(v.hover_thrust, abs=0.005)


def _write(tmp_path, mutate):
    data = yaml.safe_load(open(load_vehicle("antx").source))
    mutate(data)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d["physics"].update(mass=-1.0), r"physics.mass = -1, must be in \[0.01"),
        (lambda d: d["physics"].update(masss=1.0), r"physics.masss is not a known field"),
        (lambda d: d["physics"].update(inertia=[1, 2]), r"physics.inertia .* list of 3"),
        (lambda d: d["px4"].update(MPC_XY_P=7.0), r"MPC_XY_P = 7, must be in \[0, 2\]"),
        (lambda d: d["px4"].update(NOT_A_PARAM=1.0), r"px4.NOT_A_PARAM is not a PX4 parameter"),
        (lambda d: d["loops"].update(inner_hz=300.0), r"loops.inner_hz = 300, must divide"),
        (lambda d: d["physics"].update(rig="roll"), r"physics.rig = 'roll', must be one of"),
    ],
)
def test_bad_vehicle_files_are_refused(tmp_path, mutate, message):
    with pytest.raises(ConfigError, match=message):
        load_vehicle(str(_write(tmp_path, mutate)))


def test_unknown_profile(tmp_path):
    with pytest.raises(ConfigError, match="has no profile 'ch99'"):
        load_vehicle("antx", "ch99")


def test_param_store_live_changes_and_ranges():
    store = ParamStore()
    v0 = store.version
    store.set("MPC_XY_P", 1.2)
    assert store["MPC_XY_P"] == 1.2 and store.version == v0 + 1
    with pytest.raises(ParamError, match=r"MPC_XY_P = 3, must be in \[0, 2\]"):
        store.set("MPC_XY_P", 3.0)
    with pytest.raises(ParamError, match="must be an integer"):
        store.set("COM_OBL_RC_ACT", 1.5)
    with pytest.raises(ParamError, match="unknown parameter"):
        store.set("NOPE", 1.0)
