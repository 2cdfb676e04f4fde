"""The interface package built from msg/: every definition is importable and round-trips CDR."""
import pathlib

import pytest
from rclpy.serialization import deserialize_message, serialize_message

MSG_DIR = pathlib.Path(__file__).resolve().parents[2] / "msg"


def test_every_definition_in_msg_is_built():
    import poi_interfaces.msg as msgs
    import poi_interfaces.srv as srvs

    for path in sorted((MSG_DIR / "msg").glob("*.msg")):
        assert hasattr(msgs, path.stem), path.name
    for path in sorted((MSG_DIR / "srv").glob("*.srv")):
        assert hasattr(srvs, path.stem), path.name


def test_sensor_tick_round_trips_with_radio_bytes():
    from poi_interfaces.msg import RadioPacket, SensorTick

    tick = SensorTick(tick=42, robot_id=3, final=False)
    tick.ground.colour = tick.ground.BLACK
    tick.ground.white_ticks, tick.ground.black_ticks = 5, 7
    tick.proximity.readings = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 1.0]
    tick.radio = [RadioPacket(sender=1, kind=RadioPacket.KIND_BLOCK, payload=b"\x00\xffrlp", stamp_tick=41)]
    back = deserialize_message(serialize_message(tick), SensorTick)
    assert back.tick == 42 and back.ground.colour == 1 and back.ground.black_ticks == 7
    assert bytes(back.radio[0].payload) == b"\x00\xffrlp" and back.radio[0].kind == 3
    assert list(back.proximity.readings)[-1] == pytest.approx(1.0)


def test_sign_service_fields():
    from poi_interfaces.srv import Sign

    req = Sign.Request(robot_address="0x" + "11" * 20, chain_id=1337, timestamp=5, nonce="n1",
                       signature=b"\x01" * 65, enrollment_token="t")
    assert bytes(req.signature) == b"\x01" * 65
    res = Sign.Response(ok=True, certificate=b"c", controller_address="0x" + "22" * 20, expiry=9, serial=1)
    assert res.ok and res.serial == 1
    assert Sign.__module__.startswith("poi_interfaces.srv")
