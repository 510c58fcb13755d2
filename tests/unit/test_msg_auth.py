"""ecolc_common.msg_auth and source_gate: tags, replay, key files, binding and merging."""
import hashlib
import hmac
import os
import stat
import struct
from types import SimpleNamespace as NS

import pytest

from ecolc_common import msg_auth
from ecolc_common.source_gate import (FOREIGN_PUBLISHER, KEY_MISMATCH, UNKNOWN_NODE_NAME, SourceGate, merge_by_key,
                                       node_matches)

KEY = bytes(range(32))


def command(seq=0, accel=1.5, sec=12, nanosec=500_000_000):
    return NS(sequence=seq, tag=b"", header=NS(stamp=NS(sec=sec, nanosec=nanosec), frame_id=""),
              accel_mps2=accel, plan_dt_s=0.5, planned_accel_mps2=[accel, 0.0], mode=0, reason="",
              cause="", solve_time_s=0.01)


def report(vid, t, pos):
    return NS(vehicle_id=vid, lane=1, position_m=pos, speed_mps=10.0, accel_mps2=0.0,
              stamp=NS(sec=int(t), nanosec=int(round((t % 1) * 1e9))), has_leader=False,
              gap_m=float("nan"), leader_speed_mps=float("nan"))


def test_command_tag_is_hmac_sha256_of_the_documented_encoding():
    msg = command(seq=7)
    payload = (b"ecolc/AccelCommand/2" + struct.pack("<Q", 7) + struct.pack("<iI", 12, 500_000_000)
               + struct.pack("<I", 0) + struct.pack("<d", 1.5) + struct.pack("<d", 0.5)
               + struct.pack("<I", 2) + struct.pack("<2d", 1.5, 0.0) + bytes([0])
               + struct.pack("<I", 0) + struct.pack("<I", 0) + struct.pack("<d", 0.01))
    assert msg_auth.accel_command_payload(msg) == payload
    assert msg_auth.compute_tag(KEY, payload) == hmac.new(KEY, payload, hashlib.sha256).digest()


def test_signed_command_verifies_and_any_change_or_replay_is_rejected():
    signer = msg_auth.Signer(KEY, msg_auth.accel_command_payload, first_sequence=100)
    verifier = msg_auth.Verifier(KEY, msg_auth.accel_command_payload)
    first = signer.sign(command())
    assert first.sequence == 101 and len(first.tag) == 32
    assert verifier.check(first) is None
    assert verifier.check(first) == msg_auth.REPLAYED_SEQUENCE          # same sequence again
    second = signer.sign(command(accel=0.5))
    second.accel_mps2 = 2.5                                            # altered after signing
    assert verifier.check(second) == msg_auth.BAD_TAG
    assert verifier.check(command(seq=500)) == msg_auth.UNAUTHENTICATED  # no tag
    other = msg_auth.Signer(bytes(32), msg_auth.accel_command_payload, first_sequence=900).sign(command())
    assert verifier.check(other) == msg_auth.BAD_TAG                     # another key
    third = signer.sign(command())
    assert verifier.check(third) is None and verifier.last_sequence == 103


def test_v2v_tag_covers_every_report_field():
    signer = msg_auth.Signer(KEY, msg_auth.v2v_array_payload, first_sequence=0)
    verifier = msg_auth.Verifier(KEY, msg_auth.v2v_array_payload)
    arr = NS(header=NS(stamp=NS(sec=3, nanosec=0), frame_id=""), reports=[report("a", 3.0, 10.0)], sequence=0, tag=b"")
    signer.sign(arr)
    arr.reports[0].position_m = 11.0
    assert verifier.check(arr) == msg_auth.BAD_TAG
    arr.reports[0].position_m = 10.0
    assert verifier.check(arr) is None


def test_key_file_is_private_and_checked(tmp_path):
    path = msg_auth.generate_key_file(tmp_path / "k" / "launch.key")
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert len(msg_auth.load_key(path)) == 32
    with pytest.raises(FileExistsError):
        msg_auth.generate_key_file(path)
    os.chmod(path, 0o640)
    with pytest.raises(msg_auth.KeyFileError, match="chmod 600"):
        msg_auth.load_key(path)
    bad = tmp_path / "short.key"
    bad.write_text("abcd\n")
    os.chmod(bad, 0o600)
    with pytest.raises(msg_auth.KeyFileError, match="2 bytes"):
        msg_auth.load_key(bad)
    with pytest.raises(msg_auth.KeyFileError):
        msg_auth.load_key(tmp_path / "missing.key")
    assert msg_auth.keygen_main([str(tmp_path / "cli.key")]) == 0
    assert msg_auth.keygen_main([str(tmp_path / "cli.key")]) == 1
    first = msg_auth.load_key(tmp_path / "cli.key")
    assert msg_auth.keygen_main(["--force", str(tmp_path / "cli.key")]) == 0     # a new launch, a new key
    assert msg_auth.load_key(tmp_path / "cli.key") != first
    assert stat.S_IMODE(os.stat(tmp_path / "cli.key").st_mode) == 0o600
    assert msg_auth.keygen_main(["--force"]) == 2


def test_node_binding_by_name_or_full_name():
    assert node_matches("ecolc_controller", "ecolc_controller", "/car1")
    assert not node_matches("ecolc_controller", "rogue", "/")
    assert node_matches("/car1/ecolc_controller", "ecolc_controller", "/car1")
    assert not node_matches("/car1/ecolc_controller", "ecolc_controller", "/")


def test_foreign_publisher_is_an_alarm_and_without_authentication_rejects_everything():
    gate = SourceGate("/ego/accel_cmd", "ecolc_controller")
    assert gate.set_publishers([("ecolc_controller", "/")]) == ([], [])
    assert gate.admit(command()) is None
    assert gate.set_publishers([("ecolc_controller", "/"), ("rogue", "/")]) == (["/rogue"], [])
    assert gate.set_publishers([("ecolc_controller", "/"), ("rogue", "/")]) == ([], [])   # alarm once
    assert gate.unsafe and gate.admit(command()) == FOREIGN_PUBLISHER
    assert gate.set_publishers([("ecolc_controller", "/")]) == ([], ["/rogue"])
    assert not gate.unsafe and gate.admit(command()) is None
    assert gate.alarms == 1 and gate.rejected == {FOREIGN_PUBLISHER: 1}


def test_with_authentication_a_foreign_publisher_only_raises_the_alarm():
    gate = SourceGate("/ego/accel_cmd", "ecolc_controller", msg_auth.Verifier(KEY, msg_auth.accel_command_payload))
    gate.set_publishers([("ecolc_controller", "/"), ("rogue", "/")])
    assert gate.foreign == ("/rogue",) and not gate.unsafe
    signed = msg_auth.Signer(KEY, msg_auth.accel_command_payload, first_sequence=1).sign(command())
    assert gate.admit(command(seq=99)) == msg_auth.UNAUTHENTICATED
    assert gate.admit(signed) is None
    assert gate.rejected == {msg_auth.UNAUTHENTICATED: 1}


def test_unbound_gate_does_no_graph_detection():
    gate = SourceGate("/v2v", "")
    assert gate.set_publishers([("anyone", "/")]) == ([], []) and not gate.unsafe


def test_merge_by_vehicle_newest_wins_order_kept():
    first = [report("a", 5.0, 10.0), report("b", 5.0, 20.0), report("c", 4.5, 30.0)]
    second = [report("c", 5.0, 31.0), report("b", 4.5, 19.0), report("d", 5.0, 40.0), report("a", 5.0, 11.0)]
    merged = merge_by_key(first, second, lambda r: r.vehicle_id, lambda r: r.stamp.sec + r.stamp.nanosec * 1e-9)
    assert [(r.vehicle_id, r.position_m) for r in merged] == [("a", 11.0), ("b", 20.0), ("c", 31.0), ("d", 40.0)]


def test_failed_authentication_from_the_bound_source_alone_is_a_key_mismatch():
    gate = SourceGate("/ego/accel_cmd", "ecolc_controller", msg_auth.Verifier(KEY, msg_auth.accel_command_payload))
    gate.set_publishers([("ecolc_controller", "/")])
    other = msg_auth.Signer(bytes(32), msg_auth.accel_command_payload, first_sequence=1).sign(command())
    assert gate.admit(other) == KEY_MISMATCH            # signed, but with another key
    assert gate.admit(command(seq=5)) == KEY_MISMATCH   # no tag at all (sender has no key)
    assert gate.key_mismatch and gate.rejected == {KEY_MISMATCH: 2}


def test_once_a_message_verified_a_failure_is_not_a_key_mismatch():
    gate = SourceGate("/ego/accel_cmd", "ecolc_controller", msg_auth.Verifier(KEY, msg_auth.accel_command_payload))
    gate.set_publishers([("ecolc_controller", "/")])
    assert gate.admit(msg_auth.Signer(KEY, msg_auth.accel_command_payload, first_sequence=1).sign(command())) is None
    assert gate.admit(command(seq=99)) == msg_auth.UNAUTHENTICATED
    assert not gate.key_mismatch


def test_a_tagged_message_at_a_gate_without_key_is_a_key_mismatch_only_when_flagged():
    signed = msg_auth.Signer(KEY, msg_auth.accel_command_payload, first_sequence=1).sign(command())
    assert SourceGate("/v2v", "sumo_bridge").admit(signed) is None             # replayed, tags ignored
    gate = SourceGate("/ego/accel_cmd", "ecolc_controller", flag_tagged=True)
    assert gate.admit(command()) is None                                       # untagged: accepted
    assert gate.admit(signed) == KEY_MISMATCH and gate.key_mismatch


def test_nodes_still_in_discovery_are_not_foreign():
    gate = SourceGate("/v2v", "sumo_bridge")
    assert gate.set_publishers([("sumo_bridge", "/"), (UNKNOWN_NODE_NAME, "_NODE_NAMESPACE_UNKNOWN_")]) == ([], [])
    assert gate.foreign == () and gate.alarms == 0
    assert gate.set_publishers([("sumo_bridge", "/"), ("rogue", "/")]) == (["/rogue"], [])
