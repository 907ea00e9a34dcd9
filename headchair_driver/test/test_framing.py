"""Frame encoding, CRC and the resynchronizing parser: every rejection path, with exact counts."""
import math
import random

import pytest

from headchair_driver.core import (CHAIR_TO_HOST, HOST_TO_CHAIR, CmdVel, Fault, FrameParser,
                                   FrameType, Heartbeat, Hello, HelloAck, ProtocolError,
                                   SequenceTracker, Status, Telemetry, crc16, decode, encode,
                                   encode_frame)
from headchair_driver.core.framing import Frame
from headchair_driver.core.messages import from_fixed, to_fixed

TELEMETRY = Telemetry(0.512, -0.25, Status.HANDSHAKE_OK | Status.CMD_ACTIVE, Fault.NONE, 41)


def _chair_parser() -> FrameParser:
    return FrameParser(CHAIR_TO_HOST)


def test_crc16_is_ccitt_false_check_value():
    """The documented test vector: CRC-16/CCITT-FALSE('123456789') = 0x29B1."""
    assert crc16(b'123456789') == 0x29B1


@pytest.mark.parametrize('msg, seq, wire', [
    (CmdVel(0.5, -0.25), 7, 'aa 55 04 02 07 f4 01 06 ff 46 0a'),
    (Hello(), 0, 'aa 55 02 01 00 01 00 0a 10'),
    (HelloAck(1, 0, True), 0, 'aa 55 03 81 00 01 00 01 60 6f'),
    (Heartbeat(), 3, 'aa 55 00 03 03 ac a9'),
    (Telemetry(0.498, -0.285, Status(7), Fault.NONE, 7), 42,
     'aa 55 07 82 2a f2 01 e3 fe 07 00 07 67 79'),
])
def test_documented_example_frames(msg, seq, wire):
    """docs/chair.md's example frames are byte-exact (what firmware authors test against)."""
    assert encode(msg, seq).hex(' ') == wire


@pytest.mark.parametrize('msg', [Hello(), HelloAck(1, 0, True), HelloAck(2, 3, False),
                                 CmdVel(1.234, -0.567), Heartbeat(), TELEMETRY])
def test_every_message_round_trips(msg):
    """encode -> parse -> decode gives the message back (velocities to 1 mm/s, 1 mrad/s)."""
    lengths = HOST_TO_CHAIR if isinstance(msg, (Hello, CmdVel, Heartbeat)) else CHAIR_TO_HOST
    frames = FrameParser(lengths).feed(encode(msg, 200))
    assert len(frames) == 1 and frames[0].seq == 200
    assert decode(frames[0]) == msg


def test_fixed_point_saturates_and_refuses_non_finite():
    """Out-of-range speeds saturate (never wrap to the opposite sign); NaN/inf are refused."""
    assert to_fixed(100.0) == 32767 and to_fixed(-100.0) == -32767
    assert from_fixed(to_fixed(0.0004)) == 0.0 and from_fixed(to_fixed(0.0006)) == 0.001
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match='finite'):
            to_fixed(bad)


def test_byte_by_byte_and_random_chunks_give_every_frame():
    """Frames split at any point across reads are reassembled, none lost or invented."""
    rng = random.Random(3)
    stream = b''.join(encode(TELEMETRY, i & 0xFF) for i in range(300))
    for chunking in ('bytes', 'random'):
        parser, frames, i = _chair_parser(), [], 0
        while i < len(stream):
            n = 1 if chunking == 'bytes' else rng.randint(1, 40)
            frames += parser.feed(stream[i:i + n])
            i += n
        assert [f.seq for f in frames] == [i & 0xFF for i in range(300)]
        assert parser.stats.bytes_skipped == 0 and parser.pending == 0


def test_garbage_without_sync_is_skipped_and_counted_exactly():
    """Noise between frames is counted byte for byte and the frames around it survive."""
    rng = random.Random(5)
    garbage = bytes(rng.choice([b for b in range(256) if b != 0xAA]) for _ in range(997))
    parser = _chair_parser()
    frames = parser.feed(encode(TELEMETRY, 1) + garbage + encode(TELEMETRY, 2))
    assert [f.seq for f in frames] == [1, 2]
    assert parser.stats.bytes_skipped == 997 and parser.stats.frames == 2


def test_random_garbage_never_crashes_and_frames_after_it_are_found():
    """Any byte soup (sync bytes included) is survived; a frame after it is always recovered."""
    rng = random.Random(11)
    for trial in range(200):
        parser = _chair_parser()
        soup = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 300)))
        parser.feed(soup)
        # A bounded run of zeros flushes any half-open header, then a frame must come through.
        frames = parser.feed(b'\x00' * 12 + encode(TELEMETRY, 9))
        assert frames and frames[-1] == Frame(int(FrameType.TELEMETRY), 9,
                                              encode(TELEMETRY, 9)[5:-2]), trial


def test_bad_crc_frame_rejected_and_next_frame_recovered():
    """A frame with a corrupted payload byte is a CRC error; every one of its bytes is skipped."""
    bad = bytearray(encode(TELEMETRY, 4))
    bad[7] ^= 0x10
    parser = _chair_parser()
    frames = parser.feed(bytes(bad) + encode(TELEMETRY, 5))
    assert [f.seq for f in frames] == [5]
    assert parser.stats.crc_errors == 1 and parser.stats.bytes_skipped == len(bad)


def test_every_single_bit_flip_is_rejected():
    """Exhaustive: each of the 96 one-bit corruptions of a telemetry frame is refused."""
    good = encode(TELEMETRY, 77)
    for bit in range(len(good) * 8):
        corrupt = bytearray(good)
        corrupt[bit // 8] ^= 1 << (bit % 8)
        parser = _chair_parser()
        frames = parser.feed(bytes(corrupt) + encode(TELEMETRY, 78))
        assert [f.seq for f in frames] == [78], bit
        s = parser.stats
        assert s.crc_errors + s.malformed <= 1 and s.bytes_skipped == len(good), bit


def test_truncated_frame_then_good_frame():
    """A frame cut after its header costs one CRC error; the following frame is recovered."""
    parser = _chair_parser()
    frames = parser.feed(encode(TELEMETRY, 1)[:6] + encode(TELEMETRY, 2))
    assert [f.seq for f in frames] == [2]
    assert parser.stats.crc_errors == 1 and parser.stats.bytes_skipped == 6


def test_unknown_type_or_wrong_length_is_malformed_at_once():
    """A header the receiver cannot accept is rejected on its 5th byte, without waiting."""
    parser = _chair_parser()
    assert parser.feed(encode_frame(0x42, 0, b'xy')) == []
    assert parser.feed(encode_frame(int(FrameType.TELEMETRY), 0, b'short')) == []
    assert parser.feed(encode(CmdVel(0.1, 0.1), 3)) == []  # host-to-chair type at the host
    assert parser.stats.malformed == 3 and parser.pending == 0
    header_only = FrameParser(CHAIR_TO_HOST)
    header_only.feed(b'\xaa\x55\x20\x82\x00')
    assert header_only.stats.malformed == 1 and header_only.pending == 0


def test_decode_refuses_frames_that_bypassed_the_length_table():
    """decode() is strict on its own: wrong payload size or unknown type raise ProtocolError."""
    with pytest.raises(ProtocolError, match='0x82'):
        decode(Frame(int(FrameType.TELEMETRY), 0, b'\x00'))
    with pytest.raises(ProtocolError, match='0x7f'):
        decode(Frame(0x7F, 0, b''))


def test_encode_frame_validates_fields():
    with pytest.raises(ValueError, match='one byte'):
        encode_frame(0x100, 0)
    with pytest.raises(ValueError, match='exceeds'):
        encode_frame(1, 0, bytes(33))


def test_sequence_tracker_counts_gaps_across_wraparound():
    """Lost frames are the jump in the 8-bit sequence, wrap-around included."""
    t = SequenceTracker()
    assert [t.update(s) for s in (250, 251, 254, 255, 0, 3)] == [0, 0, 2, 0, 0, 2]
    assert t.gaps == 4
    t.reset()
    assert t.update(100) == 0 and t.gaps == 4
