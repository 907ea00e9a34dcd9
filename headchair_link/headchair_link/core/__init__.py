"""Pure core of the link relay (no rclpy): frames, replay window, keys, channels, ends."""
from .channels import HEARTBEAT, LINK_PREFIX, ROLES, SPLITS, Channel, channels
from .frame import BadSignature, Frame, FrameError, key_id, sign, verify
from .keys import DEFAULT_KEY_FILE, KeyFileError, new_key, parse_code, read_key, write_key
from .relay import DROP_REASONS, LinkWatch, Signer, Verdict, Verifier
from .remote_call import (CALIBRATE_ANSWER, CALIBRATE_REQUEST, PendingCalls, decode_request,
                          encode_answer, encode_request)
from .replay import ReplayConfig, ReplayGuard

__all__ = ['BadSignature', 'CALIBRATE_ANSWER', 'CALIBRATE_REQUEST', 'PendingCalls',
           'decode_request', 'encode_answer', 'encode_request', 'Channel', 'DEFAULT_KEY_FILE',
           'DROP_REASONS', 'Frame', 'FrameError',
           'HEARTBEAT', 'KeyFileError', 'LINK_PREFIX', 'LinkWatch', 'ROLES', 'ReplayConfig',
           'ReplayGuard', 'SPLITS', 'Signer', 'Verdict', 'Verifier', 'channels', 'key_id',
           'new_key', 'parse_code', 'read_key', 'sign', 'verify', 'write_key']
