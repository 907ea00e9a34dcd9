"""``headchair_pair``: make the pairing key on one computer, install it on the other.

    headchair_pair new  [--key-file F] [--force]   # prints the pairing code once
    headchair_pair join CODE [--key-file F] [--force]
    headchair_pair show [--key-file F]             # key id only, never the key

The code is the key itself (64 hex characters): carry it by hand or over a channel you trust
(not the link it protects). Both files end up mode 0600 in a 0700 directory; link_node refuses a
key file that group or others can read.
"""
from __future__ import annotations

import argparse
import pathlib
import sys
from typing import List, Optional

from .core import DEFAULT_KEY_FILE, KeyFileError, key_id, new_key, parse_code, read_key, write_key


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog='headchair_pair', description=__doc__.split('\n')[0])
    sub = parser.add_subparsers(dest='cmd', required=True)
    for name, text in (('new', 'make a key here and print its pairing code'),
                       ('join', 'store the pairing code made on the other computer'),
                       ('show', 'print the key id of the installed key')):
        p = sub.add_parser(name, help=text)
        p.add_argument('--key-file', type=pathlib.Path, default=DEFAULT_KEY_FILE,
                       help=f'where the key lives (default {DEFAULT_KEY_FILE})')
        if name == 'join':
            p.add_argument('code', help='the 64 hex characters printed by `headchair_pair new`')
        if name != 'show':
            p.add_argument('--force', action='store_true', help='replace an existing key')
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point; exit status 1 with one line on any key problem."""
    ns = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    try:
        if ns.cmd == 'show':
            print(f'{ns.key_file.expanduser()}: key id {key_id(read_key(ns.key_file)).hex()}')
            return 0
        key = new_key() if ns.cmd == 'new' else parse_code(ns.code)
        path = write_key(ns.key_file, key, overwrite=ns.force)
    except KeyFileError as exc:
        print(f'headchair_pair: {exc}', file=sys.stderr)
        return 1
    print(f'{path}: key id {key_id(key).hex()} (mode 600)')
    if ns.cmd == 'new':
        print(f'pairing code (run on the other computer: headchair_pair join CODE):\n{key.hex()}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
