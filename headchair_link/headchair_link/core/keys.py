"""The per-installation pairing key: made once, copied to the other computer, owner-only.

Like an SSH private key, a key file that group or others can read (or a directory they can
write) is refused: anyone who reads the key can steer the chair. The file holds the key as 64
hex characters; the same text is the pairing code typed on, or copied to, the other computer.
"""
from __future__ import annotations

import os
import pathlib
import secrets
import stat

from .frame import key_id

KEY_BYTES = 32
DEFAULT_KEY_FILE = pathlib.Path('~/.config/headchair/link.key')


class KeyFileError(Exception):
    """The key file is missing, malformed, or readable by others."""


def new_key() -> bytes:
    """32 bytes from the operating system's CSPRNG."""
    return secrets.token_bytes(KEY_BYTES)


def parse_code(code: str) -> bytes:
    """A pairing code (64 hex characters, spaces and dashes ignored) -> key bytes."""
    text = ''.join(c for c in code.strip() if c not in ' -\n')
    try:
        key = bytes.fromhex(text)
    except ValueError:
        raise KeyFileError('pairing code must be 64 hexadecimal characters') from None
    if len(key) != KEY_BYTES:
        raise KeyFileError(f'pairing code must be {KEY_BYTES * 2} hex characters, got {len(text)}')
    return key


def write_key(path: pathlib.Path, key: bytes, overwrite: bool = False) -> pathlib.Path:
    """Write ``key`` to ``path`` (mode 0600, its directory 0700); never replace one silently."""
    path = path.expanduser()
    if path.exists() and not overwrite:
        raise KeyFileError(f'{path} exists already (key {key_id(read_key(path)).hex()}); '
                           'pass --force to replace it: the old pairing stops working')
    path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    try:
        os.fchmod(fd, 0o600)        # the umask cannot widen it, an existing tmp cannot either
        os.write(fd, key.hex().encode() + b'\n')
        os.fsync(fd)
    finally:
        os.close(fd)
    os.replace(tmp, path)
    return path


def read_key(path: pathlib.Path) -> bytes:
    """Load a key file, refusing one that anybody but its owner can read or replace."""
    path = path.expanduser()
    try:
        st = path.stat()
    except FileNotFoundError:
        raise KeyFileError(f'no pairing key at {path}: run `headchair_pair new` on one '
                           'computer and `headchair_pair join CODE` on the other') from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        mode = stat.S_IMODE(st.st_mode)
        raise KeyFileError(f'{path} is accessible by group/others (mode {mode:o}); '
                           f'run: chmod 600 {path}')
    if st.st_uid != os.geteuid():
        raise KeyFileError(f'{path} belongs to uid {st.st_uid}, not to this user')
    parent = path.parent.stat()
    if parent.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise KeyFileError(f'{path.parent} is writable by group/others: the key could be replaced')
    return parse_code(path.read_text())
