"""Authentication of ``/ego/accel_cmd`` and ``/v2v`` messages (no rclpy).

rclpy 7.1's message info carries no publisher GID, so a subscriber cannot tell from
the callback who sent a sample. Instead the sender tags each message: an
HMAC-SHA256 (RFC 2104, Python's :mod:`hmac` / :mod:`hashlib`) over a canonical byte
encoding of its fields, its header stamp and a sequence number, with a key that only
the bound sender and its receivers can read. The receiver drops a message whose tag
does not verify (``bad_tag``), that carries none (``unauthenticated``) or whose
sequence number is not larger than the last accepted one (``replayed_sequence``).
This is the role IEEE 1609.2 signatures play for V2X messages on the air; a keyed
hash is enough when sender and receivers share a per-launch secret.

Key file: 32 random bytes as 64 hex characters, created with mode 0600
(:func:`generate_key_file`, or ``tools/run ecolc_common keygen FILE`` by hand).
:func:`load_key` refuses a file that group or others may read.

The sequence number starts at the sender's wall time in nanoseconds when it is
created, so a restarted sender (same key file) continues above what its receivers
already accepted.
"""
from __future__ import annotations

import hashlib
import hmac
import os
import secrets
import stat
import struct
import sys
import time
from pathlib import Path
from typing import Callable

from ecolc_common.cli import UserError

KEY_BYTES = 32
TAG_BYTES = 32

#: Rejection reasons of :meth:`Verifier.check`.
UNAUTHENTICATED = "unauthenticated"
BAD_TAG = "bad_tag"
REPLAYED_SEQUENCE = "replayed_sequence"


class KeyFileError(UserError):
    """A key file that is missing, malformed or readable by others (a user error: one
    ``error:`` line and exit code 2 from a node's executable)."""


def generate_key_file(path: str | Path, replace: bool = False) -> Path:
    """Create ``path`` with a fresh random key, mode 0600 (fails if it exists, unless
    ``replace``: then the old file is removed first, never rewritten in place, so no
    other reader keeps a handle that sees the new key)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if replace:
        path.unlink(missing_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as f:
        f.write(secrets.token_hex(KEY_BYTES) + "\n")
    os.chmod(path, 0o600)   # whatever the umask
    return path


def load_key(path: str | Path) -> bytes:
    """The key in ``path``; :class:`KeyFileError` if it is not a private 32-byte hex key."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        text = path.read_text().strip()
    except OSError as exc:
        raise KeyFileError(f"key file {path}: {exc.strerror or exc}") from exc
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise KeyFileError(f"key file {path} is accessible by group or others "
                           f"(mode {stat.S_IMODE(mode):o}); chmod 600 it")
    try:
        key = bytes.fromhex(text)
    except ValueError as exc:
        raise KeyFileError(f"key file {path}: not hex") from exc
    if len(key) != KEY_BYTES:
        raise KeyFileError(f"key file {path}: {len(key)} bytes, need {KEY_BYTES}")
    return key


# -- canonical encodings -----------------------------------------------------------
def _f64(x) -> bytes:
    return struct.pack("<d", float(x))


def _text(s: str) -> bytes:
    b = str(s).encode("utf-8")
    return struct.pack("<I", len(b)) + b


def _stamp(t) -> bytes:
    return struct.pack("<iI", int(t.sec), int(t.nanosec))


def accel_command_payload(msg) -> bytes:
    """Bytes an ``ecolc_msgs/AccelCommand`` tag covers: every field but the tag."""
    planned = list(msg.planned_accel_mps2)
    return b"".join([
        b"ecolc/AccelCommand/2", struct.pack("<Q", int(msg.sequence)), _stamp(msg.header.stamp),
        _text(msg.header.frame_id), _f64(msg.accel_mps2), _f64(msg.plan_dt_s),
        struct.pack("<I", len(planned)), struct.pack(f"<{len(planned)}d", *planned),
        struct.pack("<B", int(msg.mode)), _text(msg.reason), _text(msg.cause),
        _f64(msg.solve_time_s)])


def v2v_array_payload(msg) -> bytes:
    """Bytes an ``ecolc_msgs/V2VArray`` tag covers: header, sequence and every report."""
    parts = [b"ecolc/V2VArray/1", struct.pack("<Q", int(msg.sequence)), _stamp(msg.header.stamp),
             _text(msg.header.frame_id), struct.pack("<I", len(msg.reports))]
    for r in msg.reports:
        parts += [_text(r.vehicle_id), struct.pack("<B", int(r.lane)), _f64(r.position_m), _f64(r.speed_mps),
                  _f64(r.accel_mps2), _stamp(r.stamp), struct.pack("<B", bool(r.has_leader)), _f64(r.gap_m),
                  _f64(r.leader_speed_mps)]
    return b"".join(parts)


def compute_tag(key: bytes, payload: bytes) -> bytes:
    """HMAC-SHA256 of ``payload`` under ``key`` (32 bytes)."""
    return hmac.new(key, payload, hashlib.sha256).digest()


class Signer:
    """Sets ``sequence`` and ``tag`` of each outgoing message (sequence strictly rising)."""

    def __init__(self, key: bytes, payload: Callable[[object], bytes], first_sequence: int | None = None):
        self._key = key
        self._payload = payload
        self.sequence = time.time_ns() if first_sequence is None else int(first_sequence)

    def sign(self, msg):
        self.sequence += 1
        msg.sequence = self.sequence
        msg.tag = compute_tag(self._key, self._payload(msg))
        return msg


class Verifier:
    """Checks the tag and the sequence number of incoming messages of one sender."""

    def __init__(self, key: bytes, payload: Callable[[object], bytes]):
        self._key = key
        self._payload = payload
        self.last_sequence: int | None = None

    def check(self, msg) -> str | None:
        """None if ``msg`` verifies and is new (then its sequence is remembered), else why not."""
        tag = bytes(msg.tag)
        if not tag:
            return UNAUTHENTICATED
        if len(tag) != TAG_BYTES or not hmac.compare_digest(tag, compute_tag(self._key, self._payload(msg))):
            return BAD_TAG
        seq = int(msg.sequence)
        if self.last_sequence is not None and seq <= self.last_sequence:
            return REPLAYED_SEQUENCE
        self.last_sequence = seq
        return None


def keygen_main(argv=None) -> int:
    """``tools/run ecolc_common keygen [--force] FILE``: write a new per-launch key file
    (mode 0600); ``--force`` replaces an existing one (a new launch, a new key)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    force = "--force" in argv
    args = [a for a in argv if a != "--force"]
    if len(args) != 1 or args[0].startswith("-"):
        print("usage: keygen [--force] FILE   (creates FILE with a new random key, mode 0600; "
              "--force replaces an existing FILE)", file=sys.stderr)
        return 2
    try:
        path = generate_key_file(args[0], replace=force)
    except FileExistsError:
        print(f"keygen: {args[0]} exists; keygen --force {args[0]} replaces it (one key per launch)",
              file=sys.stderr)
        return 1
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(keygen_main())
