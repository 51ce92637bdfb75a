"""Parameter table (what the owners declare), persistent store and the MAVLink parameter
protocol (every message goes through real MAVLink 2 bytes: GCS -> vehicle -> GCS)."""
import json
import math
import struct

import pytest
from pymavlink.dialects.v20 import common as mavlink

from autopilot.flight.control.design import ControllerConfig, LqrWeights, preset
from autopilot.flight.state_estimate import AidingConfig
from autopilot.mavlink.params import (
    BURST,
    PARAM_DEFS,
    PARAM_OWNERS,
    ParamProtocol,
    ParamStore,
    apply_preset,
    decode_value,
    default_params_path,
    encode_value,
)
from autopilot.parameters import INERT_PREFIX, INT32, REAL32, ParamDef, collect, configured, declared, param_values
from coax_link.wire import new_mavlink, pack

SYS, COMP = 1, 1


@pytest.fixture
def store():
    return ParamStore()


@pytest.fixture
def proto(store):
    return ParamProtocol(store, new_mavlink(SYS, COMP))


@pytest.fixture
def gcs():
    return new_mavlink(255, 190)


def received(proto, gcs, msgs):
    """Messages from the vehicle as the GCS parses them."""
    return [m for out in msgs for m in gcs.parse_buffer(pack(proto.mav, out))]


def exchange(proto, gcs, msg):
    """Send ``msg`` from the GCS to the vehicle; the vehicle's direct replies, as received."""
    [rx] = proto.mav.parse_buffer(pack(gcs, msg))
    return received(proto, gcs, proto.handle(rx))


def param_set(gcs, name, value, kind, target=(SYS, COMP)):
    mav_type = mavlink.MAV_PARAM_TYPE_INT32 if kind == INT32 else mavlink.MAV_PARAM_TYPE_REAL32
    return gcs.param_set_encode(*target, name.encode(), encode_value(kind, value), mav_type)


def read(gcs, name="", index=-1, target=(SYS, COMP)):
    return gcs.param_request_read_encode(*target, name.encode(), index)


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def bits(x):
    return struct.unpack("<I", struct.pack("<f", x))[0]


def crc32part_reference(data, crc):
    """NuttX/PX4 crc32part, bit by bit."""
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


# --- table --------------------------------------------------------------------------------
def test_table_has_px4_names_qgc_needs_and_our_own():
    names = {d.name for d in PARAM_DEFS}
    qgc = {"BAT_CRIT_THR", "BAT_EMERGEN_THR", "BAT_LOW_THR", "BAT_N_CELLS", "BAT_V_CHARGED", "BAT_V_EMPTY",
           "BAT_V_LOAD_DROP", "CAL_ACC0_ID", "CAL_GYRO0_ID", "SENS_BOARD_ROT", "SENS_BOARD_X_OFF",
           "SENS_BOARD_Y_OFF", "SENS_BOARD_Z_OFF", "SENS_DPRES_OFF", "TRIG_MODE", "UAVCAN_ENABLE"}
    qgc |= {f"CAL_MAG{i}_{s}" for i in range(4) for s in ("ID", "ROT")}
    issue = {"MIS_TAKEOFF_ALT", "RTL_RETURN_ALT", "MPC_XY_CRUISE", "MPC_Z_VEL_MAX_UP", "MPC_Z_VEL_MAX_DN",
             "MPC_LAND_SPEED", "NAV_ACC_RAD", "COM_DISARM_LAND", "COM_DISARM_PRFLT", "COM_OF_LOSS_T",
             "COM_OBL_RC_ACT", "NAV_DLL_ACT", "COM_DL_LOSS_T", "COM_RC_IN_MODE", "MAV_SYS_ID", "SYS_AUTOSTART",
             "BAT_CAPACITY", "COAX_FF_EN", "COAX_INT_EN", "COAX_EKF_GPS", "COAX_EKF_BARO", "COAX_EKF_MAG"}
    assert qgc | issue <= names
    assert len(names) == len(PARAM_DEFS)
    assert sum(n.startswith("COAX_LQR_") for n in names) == 16 + 4 + 3 + 2
    assert [d.name for d in PARAM_DEFS] == sorted(names)  # PX4's alphabetical index order
    store = ParamStore()
    assert store["SYS_AUTOSTART"] != 0 and store["COM_RC_IN_MODE"] == 4
    assert store["MIS_TAKEOFF_ALT"] == 2.0 and store["MPC_XY_CRUISE"] == 0.5


def test_every_parameter_is_described_grouped_in_range_and_declared_once(store):
    """The table is complete enough to serve as PX4's parameter metadata."""
    for name in store.names:
        d = store.definition(name)
        assert d.description.removeprefix(INERT_PREFIX).strip() and d.group.strip(), name
        assert d.min <= d.default <= d.max, name
    owned = [d.name for o in PARAM_OWNERS for d in declared(o)]
    assert len(owned) == len(set(owned)) and set(owned) <= set(store.names)
    assert len(store) == len({d.name for d in PARAM_DEFS}) == len(PARAM_DEFS)
    with pytest.raises(ValueError, match="COAX_EKF_GPS declared twice"):
        collect([AidingConfig, ControllerConfig, AidingConfig])


def test_mav_sys_id_and_qgc_setup_ids_say_they_are_inert():
    defs = {d.name: d for d in PARAM_DEFS}
    inert = {"MAV_SYS_ID", "SYS_AUTOSTART", "CAL_ACC0_ID", "CAL_GYRO0_ID", "SENS_BOARD_ROT", "SENS_DPRES_OFF",
             "TRIG_MODE", "UAVCAN_ENABLE"} | {f"CAL_MAG{i}_{s}" for i in range(4) for s in ("ID", "ROT")} \
        | {f"SENS_BOARD_{a}_OFF" for a in "XYZ"}
    assert {n for n, d in defs.items() if d.inert} >= inert
    assert all(defs[n].description.startswith("INERT: ") for n in inert)
    assert "--instance" in defs["MAV_SYS_ID"].description
    assert not any(defs[n].inert for n in ("COAX_FF_EN", "COAX_EKF_MAG", "COAX_LQR_Q_X"))


def test_a_declaring_field_defaults_to_its_parameter():
    """One default per knob: each owner's field defaults are its parameters' defaults."""
    defs = {d.name: d for d in PARAM_DEFS}
    for owner in PARAM_OWNERS:
        assert param_values(owner()) == {d.name: defs[d.name].default for d in declared(owner)}, owner
    assert ControllerConfig().weights == LqrWeights() and ControllerConfig().feedforward is True


def test_a_tuple_of_weights_declares_one_parameter_per_element_in_field_order():
    names = [d.name for d in declared(LqrWeights)]
    w = LqrWeights()
    assert len(names) == len(w.q) + len(w.r) + len(w.q_int) + len(w.q_rotor) == 25
    assert names[:3] == ["COAX_LQR_Q_X", "COAX_LQR_Q_Y", "COAX_LQR_Q_Z"] and names[8] == "COAX_LQR_Q_DX"
    assert names[16:] == ["COAX_LQR_R_TP", "COAX_LQR_R_TR", "COAX_LQR_R_W1", "COAX_LQR_R_W2", "COAX_LQR_I_X",
                          "COAX_LQR_I_Y", "COAX_LQR_I_Z", "COAX_LQR_W_1", "COAX_LQR_W_2"]
    assert configured(LqrWeights, {n: float(i) for i, n in enumerate(names)}).q[8] == 8.0


def test_param_def_refuses_bad_definitions():
    with pytest.raises(ValueError, match="1-16"):
        ParamDef("COAX_NAME_TOO_LONG", REAL32, 0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"not in \[0, 1\]"):
        ParamDef("A", REAL32, 2.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="bytewise"):
        ParamDef("A", INT32, 0, -(1 << 23), 0)  # would include signalling-NaN bit patterns
    with pytest.raises(ValueError, match="kind"):
        ParamDef("A", "INT8", 0, 0, 1)


# --- store --------------------------------------------------------------------------------
def test_set_checks_name_type_nan_and_range_and_keeps_the_old_value(store):
    assert "unknown parameter" in store.set("NO_SUCH_PARAM", 1.0)
    assert "NaN" in store.set("NAV_ACC_RAD", math.nan)
    assert "integer" in store.set("COAX_FF_EN", 0.5)
    assert "not a number" in store.set("COAX_FF_EN", "1")
    assert store.set("MPC_XY_CRUISE", 9.0) == "MPC_XY_CRUISE: 9 not in [0.05, 3]"
    assert store["NAV_ACC_RAD"] == 0.3 and store["COAX_FF_EN"] == 1 and store["MPC_XY_CRUISE"] == 0.5
    assert store.set("COAX_FF_EN", 0.0) is None
    assert store["COAX_FF_EN"] == 0 and isinstance(store["COAX_FF_EN"], int)
    assert store.set("MPC_XY_CRUISE", 3.0) is None  # limits are inclusive
    assert store.set("NAV_ACC_RAD", f32(0.05)) is None  # the float32 of the limit, as it comes off the wire


def test_subscribers_hear_each_change_once_and_no_refusals(store):
    heard = []
    store.subscribe(lambda name, value: heard.append((name, value)))
    assert store.set("MPC_XY_CRUISE", 1.0) is None
    assert store.set("MPC_XY_CRUISE", 1.0) is None  # unchanged: nothing to hear
    assert store.set("MPC_XY_CRUISE", 50.0) is not None
    assert store.set("COAX_INT_EN", 0) is None
    assert heard == [("MPC_XY_CRUISE", 1.0), ("COAX_INT_EN", 0)]


def test_validator_can_refuse_a_change(store):
    store.add_validator(lambda name, c: "LQR design failed" if c["COAX_LQR_Q_X"] > 1000 else None)
    heard = []
    store.subscribe(lambda name, value: heard.append(name))
    assert store.set("COAX_LQR_Q_X", 2000.0) == "COAX_LQR_Q_X: LQR design failed"
    assert store["COAX_LQR_Q_X"] == LqrWeights().q[0] and heard == []
    assert store.set("COAX_LQR_Q_X", 500.0) is None and heard == ["COAX_LQR_Q_X"]


def test_hash_is_px4s_crc_over_names_and_value_bytes_in_index_order(store):
    expected = 0
    for name in sorted(d.name for d in PARAM_DEFS):
        d = store.definition(name)
        value = struct.pack("<i" if d.kind == INT32 else "<f", d.default)
        expected = crc32part_reference(name.encode() + value, expected)
    assert store.hash() == expected == ParamStore().hash()  # the same on every run
    store.set("MIS_TAKEOFF_ALT", 3.0)
    assert store.hash() != expected


def test_controller_and_estimator_settings_from_params(store):
    assert configured(ControllerConfig, store) == ControllerConfig()
    assert configured(AidingConfig, store) == AidingConfig()
    store.set("COAX_LQR_Q_Z", 80.0)
    store.set("COAX_LQR_R_W1", 1.5)
    store.set("COAX_LQR_I_Y", 5.0)
    store.set("COAX_LQR_Q_DTHP", 2.0)
    store.set("COAX_INT_EN", 0)
    store.set("COAX_EKF_MAG", 0)
    base = ControllerConfig(rate_hz=500.0, delay_samples=1)
    ctl, w0 = configured(base, store), LqrWeights()
    w = ctl.weights
    assert w.q == w0.q[:2] + (80.0,) + w0.q[3:14] + (2.0,) + w0.q[15:]
    assert w.r == (w0.r[0], w0.r[1], 1.5, w0.r[3])
    assert w.q_int == (w0.q_int[0], 5.0, w0.q_int[2]) and w.q_rotor == w0.q_rotor
    assert (ctl.feedforward, ctl.integral) == (True, False)
    assert (ctl.rate_hz, ctl.delay_samples) == (500.0, 1)  # not parameters: kept from the base
    assert configured(AidingConfig, store) == AidingConfig(mag=False)
    assert param_values(ctl) == {d.name: store[d.name] for d in declared(ControllerConfig)}  # the inverse


# --- persistence --------------------------------------------------------------------------
def test_values_persist_across_a_restart(tmp_path):
    path = tmp_path / "sub" / "params-0.json"
    store = ParamStore(path=path)
    assert not path.exists()  # nothing changed yet
    assert store.set("MIS_TAKEOFF_ALT", 4.5) is None
    assert store.set("CAL_MAG0_ROT", 6) is None
    assert store.set("COAX_LQR_Q_X", 123.0) is None
    assert json.loads(path.read_text()) == {"CAL_MAG0_ROT": 6, "COAX_LQR_Q_X": 123.0, "MIS_TAKEOFF_ALT": 4.5}
    again = ParamStore(path=path)
    assert again["MIS_TAKEOFF_ALT"] == 4.5 and again["CAL_MAG0_ROT"] == 6 and again["COAX_LQR_Q_X"] == 123.0
    assert again.hash() == store.hash()
    assert again.set("MIS_TAKEOFF_ALT", 2.0) is None  # back to the default: no longer stored
    assert json.loads(path.read_text()) == {"CAL_MAG0_ROT": 6, "COAX_LQR_Q_X": 123.0}
    assert [p.name for p in path.parent.iterdir()] == ["params-0.json"]  # no temp files left


@pytest.mark.parametrize("content, key", [
    ("{not json", "JSON"),
    ('["MIS_TAKEOFF_ALT", 2]', "JSON object"),
    ('{"NO_SUCH_PARAM": 1}', "NO_SUCH_PARAM"),
    ('{"MIS_TAKEOFF_ALT": 2.5, "MPC_XY_CRUISE": 99}', "MPC_XY_CRUISE"),
    ('{"COAX_FF_EN": 0.5}', "COAX_FF_EN"),
    ('{"NAV_ACC_RAD": NaN}', "NAV_ACC_RAD"),
    ('{"NAV_ACC_RAD": "0.3"}', "NAV_ACC_RAD"),
])
def test_broken_file_raises_naming_file_and_key_and_is_left_alone(tmp_path, content, key):
    path = tmp_path / "params-3.json"
    path.write_text(content)
    with pytest.raises(ValueError) as err:
        ParamStore(path=path)
    assert str(path) in str(err.value) and key in str(err.value)
    assert path.read_text() == content


def test_failed_save_refuses_the_change(tmp_path):
    store = ParamStore(path=tmp_path / "data" / "params-0.json")
    (tmp_path / "data").write_text("a file where the data directory should be")
    heard = []
    store.subscribe(lambda name, value: heard.append(name))
    reason = store.set("MIS_TAKEOFF_ALT", 5.0)
    assert reason is not None and "cannot save" in reason
    assert store["MIS_TAKEOFF_ALT"] == 2.0 and heard == []


def test_default_params_path_honours_coax_sitl_data(monkeypatch, tmp_path):
    monkeypatch.setenv("COAX_SITL_DATA", str(tmp_path))
    assert default_params_path(2) == tmp_path / "params-2.json"
    monkeypatch.delenv("COAX_SITL_DATA")
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_params_path(0) == tmp_path / ".local" / "share" / "coax-sitl" / "params-0.json"


# --- protocol -----------------------------------------------------------------------------
@pytest.mark.parametrize("n", [0, 1, -1, 42, -4194304, (1 << 24) - 1, 0x7F7FFFFF, 1310988])
def test_int_encoding_is_bytewise(n):
    field = encode_value(INT32, n)
    assert struct.pack("<f", field) == struct.pack("<i", n)
    assert decode_value(INT32, field) == n


def test_int_params_travel_bytewise_both_ways(proto, gcs, store):
    [reply] = exchange(proto, gcs, read(gcs, "CAL_MAG1_ROT"))
    assert reply.param_type == mavlink.MAV_PARAM_TYPE_INT32
    assert bits(reply.param_value) == 0xFFFFFFFF  # -1 as int32 bits, not -1.0
    [reply] = exchange(proto, gcs, read(gcs, "CAL_ACC0_ID"))
    assert reply.param_value != 1310988.0 and decode_value(INT32, reply.param_value) == 1310988
    [echo] = exchange(proto, gcs, param_set(gcs, "CAL_MAG0_ROT", 12, INT32))
    assert store["CAL_MAG0_ROT"] == 12 and decode_value(INT32, echo.param_value) == 12
    [echo] = exchange(proto, gcs, param_set(gcs, "CAL_MAG0_ROT", -1, INT32))
    assert store["CAL_MAG0_ROT"] == -1 and decode_value(INT32, echo.param_value) == -1


def test_accepted_set_is_echoed_typed_with_the_new_value(proto, gcs, store):
    [echo] = exchange(proto, gcs, param_set(gcs, "MIS_TAKEOFF_ALT", 3.3, REAL32))
    assert (echo.get_type(), echo.param_id, echo.param_type) == ("PARAM_VALUE", "MIS_TAKEOFF_ALT",
                                                                 mavlink.MAV_PARAM_TYPE_REAL32)
    assert echo.param_value == f32(3.3) == store["MIS_TAKEOFF_ALT"]
    assert (echo.param_count, echo.param_index) == (len(store), store.index("MIS_TAKEOFF_ALT"))
    assert (echo.get_srcSystem(), echo.get_srcComponent()) == (SYS, COMP)
    [echo] = exchange(proto, gcs, param_set(gcs, "COAX_EKF_GPS", 0, INT32))
    assert echo.param_type == mavlink.MAV_PARAM_TYPE_INT32 and decode_value(INT32, echo.param_value) == 0
    assert store["COAX_EKF_GPS"] == 0


def test_silence_on_unknown_names_and_type_mismatch(proto, gcs, store):
    before = store.hash()
    assert exchange(proto, gcs, param_set(gcs, "NO_SUCH_PARAM", 1.0, REAL32)) == []
    assert exchange(proto, gcs, param_set(gcs, "MIS_TAKEOFF_ALT", 3, INT32)) == []  # it is a REAL32
    assert exchange(proto, gcs, param_set(gcs, "COAX_FF_EN", 0.0, REAL32)) == []  # it is an INT32
    assert exchange(proto, gcs, read(gcs, "NO_SUCH_PARAM")) == []
    assert exchange(proto, gcs, read(gcs, index=len(store))) == []
    assert store.hash() == before


def test_out_of_range_set_answers_the_old_value_and_says_why(proto, gcs, store):
    heard = []
    store.subscribe(lambda name, value: heard.append(name))
    value, text = exchange(proto, gcs, param_set(gcs, "MPC_XY_CRUISE", 9.0, REAL32))
    assert value.param_id == "MPC_XY_CRUISE" and value.param_value == 0.5 and store["MPC_XY_CRUISE"] == 0.5
    assert text.get_type() == "STATUSTEXT" and text.severity == mavlink.MAV_SEVERITY_WARNING
    assert text.text == "MPC_XY_CRUISE: 9 not in [0.05, 3]"
    value, text = exchange(proto, gcs, param_set(gcs, "NAV_ACC_RAD", math.nan, REAL32))
    assert value.param_value == f32(0.3) and "NaN" in text.text
    assert heard == []


def test_read_by_index_and_by_name(proto, gcs, store):
    [by_index] = exchange(proto, gcs, read(gcs, "ignored", index=5))
    assert by_index.param_id == store.names[5] and by_index.param_index == 5
    [by_name] = exchange(proto, gcs, read(gcs, "RTL_RETURN_ALT"))
    assert by_name.param_value == 3.0 and by_name.param_index == store.index("RTL_RETURN_ALT")
    assert by_name.param_count == len(store)
    [hash_] = exchange(proto, gcs, read(gcs, "_HASH_CHECK"))
    assert hash_.param_index == 0xFFFF and bits(hash_.param_value) == store.hash()


def test_dump_sends_the_hash_first_then_every_param_in_index_order(proto, gcs, store):
    assert exchange(proto, gcs, gcs.param_request_list_encode(SYS, COMP)) == []
    batches = []
    while batch := received(proto, gcs, proto.poll()):
        batches.append(batch)
    assert all(len(b) <= BURST for b in batches) and len(batches[0]) == BURST
    msgs = [m for b in batches for m in b]
    first, params = msgs[0], msgs[1:]
    assert first.param_id == "_HASH_CHECK" and first.param_type == mavlink.MAV_PARAM_TYPE_UINT32
    assert first.param_index == 0xFFFF  # -1 as PARAM_VALUE's uint16
    assert bits(first.param_value) == store.hash() and first.param_count == len(store)
    assert [m.param_id for m in params] == list(store.names)
    assert [m.param_index for m in params] == list(range(len(store)))
    for m in params:
        kind = store.definition(m.param_id).kind
        assert decode_value(kind, m.param_value) == (store[m.param_id] if kind == INT32 else f32(store[m.param_id]))
    assert proto.poll() == [] and not proto.dumping


def test_hash_check_set_stops_a_dump_and_a_second_request_restarts_it(proto, gcs, store):
    exchange(proto, gcs, gcs.param_request_list_encode(SYS, 0))
    assert len(proto.poll()) == BURST
    assert exchange(proto, gcs, param_set(gcs, "_HASH_CHECK", 0, INT32)) == []
    assert proto.poll() == [] and not proto.dumping
    exchange(proto, gcs, gcs.param_request_list_encode(SYS, COMP))
    proto.poll()
    exchange(proto, gcs, gcs.param_request_list_encode(SYS, COMP))  # during a dump: restart, no hash (PX4)
    assert [m.param_id for m in received(proto, gcs, proto.poll())] == list(store.names[:BURST])


def test_messages_for_other_vehicles_or_components_are_ignored(proto, gcs, store):
    assert exchange(proto, gcs, read(gcs, "MIS_TAKEOFF_ALT", target=(2, COMP))) == []
    assert exchange(proto, gcs, read(gcs, "MIS_TAKEOFF_ALT", target=(SYS, 50))) == []
    assert exchange(proto, gcs, param_set(gcs, "MIS_TAKEOFF_ALT", 4.0, REAL32, target=(2, 0))) == []
    assert store["MIS_TAKEOFF_ALT"] == 2.0
    exchange(proto, gcs, gcs.param_request_list_encode(SYS, 50))
    assert not proto.dumping
    [broadcast] = exchange(proto, gcs, read(gcs, "MIS_TAKEOFF_ALT", target=(0, 0)))
    assert broadcast.param_value == 2.0


def test_a_controller_preset_is_set_and_stored_and_default_undoes_it(tmp_path):
    path = tmp_path / "params.json"
    store = ParamStore(path=path)
    line = apply_preset(store, "paper")
    assert "COAX_LQR_Q_PHI=5" in line and "COAX_XY_BW=0" in line and "COAX_XY_TAU=0" in line
    assert configured(ControllerConfig(), store) == preset("paper")
    assert json.loads(path.read_text())["COAX_XY_BW"] == 0.0  # stored as by a PARAM_SET
    apply_preset(store, "default")
    assert configured(ControllerConfig(), store) == ControllerConfig() and json.loads(path.read_text()) == {}
