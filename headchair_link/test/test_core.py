"""The link's pure core: signatures, replay window, channel allow-list, link watch, key files."""
from __future__ import annotations

import os
import stat

import pytest

from headchair_link.core import (DROP_REASONS, HEARTBEAT, BadSignature, Frame, FrameError,
                                 KeyFileError, LinkWatch, ReplayConfig, Signer, Verifier,
                                 channels, key_id, new_key, parse_code, read_key, sign, verify,
                                 write_key)

NOW = 1_800_000_000_000_000_000
POSE = 'headchair/pose/homography'


def _verifier(key: bytes, window: float = 0.5) -> Verifier:
    return Verifier(key, [POSE, HEARTBEAT], ReplayConfig(window_s=window))


def test_a_signed_frame_round_trips_and_any_changed_byte_is_forged() -> None:
    key = new_key()
    frame = Frame(7, 42, NOW, POSE, b'\x00\x01payload')
    data = sign(key, frame)
    assert verify(key, data) == frame
    for i in range(len(data)):        # every byte, header, payload and MAC alike
        bad = bytearray(data)
        bad[i] ^= 0x01
        with pytest.raises(FrameError):
            verify(key, bytes(bad))
    with pytest.raises(BadSignature, match='not ours'):
        verify(new_key(), data)


def test_unsigned_truncated_and_foreign_bytes_are_not_frames() -> None:
    key = new_key()
    data = sign(key, Frame(1, 1, NOW, POSE, b'x'))
    for junk in (b'', b'HCL1', data[:-1][:40], b'\x00' * 200, data[:-32]):
        with pytest.raises(FrameError):
            verify(key, junk)


def test_verifier_counts_each_drop_reason_and_accepts_only_fresh_new_frames() -> None:
    key = new_key()
    v = _verifier(key)
    s = Signer(key)
    first = s.sign(POSE, b'a', NOW)
    assert v.check(first, NOW + 10_000_000).frame.payload == b'a'
    assert v.check(first, NOW + 20_000_000).reason == 'replayed'          # captured and resent
    assert v.check(first, NOW + 900_000_000).reason == 'stale'           # resent later
    assert v.check(s.sign(POSE, b'b', NOW - 600_000_000), NOW).reason == 'stale'
    assert v.check(s.sign(POSE, b'c', NOW + 600_000_000), NOW).reason == 'stale'  # future
    assert v.check(Signer(new_key()).sign(POSE, b'd', NOW), NOW).reason == 'forged'
    assert v.check(s.sign('cmd_vel', b'e', NOW), NOW).reason == 'unknown_channel'
    assert v.check(b'\x01\x02\x03', NOW).reason == 'unsigned'
    assert v.check(s.sign(POSE, b'f', NOW), NOW).frame is not None
    assert v.accepted == 2
    assert v.dropped == {'unsigned': 1, 'forged': 1, 'replayed': 1, 'stale': 3,
                         'unknown_channel': 1}
    assert set(v.dropped) == set(DROP_REASONS)


def test_a_restarted_sender_is_accepted_and_its_old_session_cannot_be_replayed() -> None:
    key = new_key()
    v = _verifier(key)
    old, new = Signer(key, session=1), Signer(key, session=2)
    captured = [old.sign(POSE, b'o', NOW + i) for i in range(3)]
    for f in captured:
        assert v.check(f, NOW).frame is not None
    assert v.check(new.sign(POSE, b'n', NOW + 5), NOW).frame is not None   # sender restarted
    assert [v.check(f, NOW + 10).reason for f in captured] == ['replayed'] * 3


def test_sequences_are_per_channel_so_reordering_across_topics_is_not_replay() -> None:
    key = new_key()
    v = _verifier(key)
    s = Signer(key)
    beat, pose = s.sign(HEARTBEAT, b'', NOW), s.sign(POSE, b'p', NOW)
    assert v.check(pose, NOW).frame is not None
    assert v.check(beat, NOW).frame is not None   # older sequence, other channel: fine


def test_link_watch_reports_loss_once_and_recovery() -> None:
    w = LinkWatch(0.3)
    assert not w.poll(10.0), 'never up: not a loss'
    assert w.good(10.0) is True
    assert w.good(10.1) is False
    assert not w.poll(10.39)
    assert w.poll(10.41) and not w.poll(10.5)
    assert w.losses == 1 and not w.healthy
    assert w.good(11.0) is True and w.healthy


def test_channel_tables() -> None:
    """What crosses per split; only vision's calibration is latched (resent every second)."""
    assert [c.topic for c in channels('angles')] == [
        'headchair/pose/homography', 'headchair/pose/flow', 'headchair/features',
        'headchair/vision/calibration']
    assert [c.topic for c in channels('angles') if c.latched] == ['headchair/vision/calibration']
    assert [c.link_topic for c in channels('images')] == [
        'headchair_link/camera/image_raw/compressed', 'headchair_link/camera/camera_info']
    with pytest.raises(ValueError):
        channels('raw')


def test_key_file_is_owner_only_and_refused_when_others_can_read_it(tmp_path) -> None:
    path = tmp_path / 'cfg' / 'link.key'
    key = new_key()
    write_key(path, key)
    assert stat.S_IMODE(path.stat().st_mode) == 0o600
    assert stat.S_IMODE(path.parent.stat().st_mode) == 0o700
    assert read_key(path) == key
    with pytest.raises(KeyFileError, match='exists already'):
        write_key(path, new_key())
    os.chmod(path, 0o644)
    with pytest.raises(KeyFileError, match='chmod 600'):
        read_key(path)
    os.chmod(path, 0o600)
    os.chmod(path.parent, 0o777)
    with pytest.raises(KeyFileError, match='writable'):
        read_key(path)
    os.chmod(path.parent, 0o700)
    with pytest.raises(KeyFileError, match='no pairing key'):
        read_key(tmp_path / 'missing.key')


def test_pairing_code_parses_with_separators_and_rejects_bad_lengths() -> None:
    key = new_key()
    code = key.hex()
    assert parse_code('-'.join(code[i:i + 8] for i in range(0, 64, 8))) == key
    for bad in (code[:-2], code + 'ab', 'zz' * 32):
        with pytest.raises(KeyFileError):
            parse_code(bad)
    assert len(key_id(key)) == 8


def test_pair_cli_new_join_show(tmp_path, capsys) -> None:
    from headchair_link.pair import main
    a, b = tmp_path / 'a.key', tmp_path / 'b.key'
    assert main(['new', '--key-file', str(a)]) == 0
    code = capsys.readouterr().out.strip().splitlines()[-1]
    assert main(['join', code, '--key-file', str(b)]) == 0
    assert read_key(a) == read_key(b)
    assert main(['new', '--key-file', str(a)]) == 1
    assert 'exists already' in capsys.readouterr().err
    assert main(['show', '--key-file', str(b)]) == 0
    assert key_id(read_key(b)).hex() in capsys.readouterr().out


def test_a_remote_calibration_gets_its_own_answer_or_none() -> None:
    """Answers go to the request with their id; a late or unknown one is refused, not kept."""
    import threading

    from headchair_link.core import PendingCalls, decode_request, encode_answer, encode_request
    calls = PendingCalls()
    first, second = calls.new(), calls.new()
    assert decode_request(encode_request(second)) == second
    with pytest.raises(ValueError):
        decode_request(b'\x01')
    timer = threading.Timer(0.05, calls.answer, [encode_answer(second, True, 'neutral eyes ✓')])
    timer.start()
    assert calls.wait(second, 2.0) == (True, 'neutral eyes ✓')
    assert calls.wait(first, 0.05) is None                  # nobody answered: a timeout
    assert not calls.answer(encode_answer(first, True, 'too late'))
    assert not calls.answer(encode_answer(99, True, 'never asked'))
    with pytest.raises(ValueError):
        calls.answer(b'short')
