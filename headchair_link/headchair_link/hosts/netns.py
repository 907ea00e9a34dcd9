"""Hosts as network namespaces on a bridge, each with its own loopback and its own /dev/shm.

Every host is a network namespace plus a private mount namespace with a fresh tmpfs on /dev/shm
(held by one idle process, entered with nsenter), so Fast DDS shared memory cannot carry data
between "computers" and a cut link cuts everything. The hosts share one bridge in a further
namespace (the switch), addresses in 198.18.0.0/15 (RFC 2544, reserved for benchmark networks),
no default route, only a multicast route for DDS discovery: nothing can leave the machine.
Everything is removed on ``close()`` and on a failed ``open``; needs root (CAP_NET_ADMIN).
"""
from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
from typing import Dict, List, Optional, Sequence

SUBNET = '198.18.13'


class NamespaceError(RuntimeError):
    """Namespaces could not be created (not root, no ip/unshare/nsenter, kernel refuses)."""


def _ip(*args: str) -> None:
    proc = subprocess.run(['ip', *args], capture_output=True, text=True)
    if proc.returncode:
        raise NamespaceError(f"ip {' '.join(args)}: {proc.stderr.strip()}")


@dataclasses.dataclass
class Host:
    """One emulated computer: its namespace, interface, address and the process holding it."""

    name: str
    netns: str
    ifname: str
    address: str
    holder: Optional[subprocess.Popen] = None

    def argv(self, argv: Sequence[str]) -> List[str]:
        """``argv`` as run inside this host (its network and its /dev/shm)."""
        return ['nsenter', '-t', str(self.holder.pid), '-m', '-n', '--', *argv]

    def popen(self, argv: Sequence[str], **kwargs) -> subprocess.Popen:
        """Start ``argv`` in this host, in its own session (so it can be stopped as a group)."""
        return subprocess.Popen(self.argv(argv), start_new_session=True, **kwargs)

    def run(self, argv: Sequence[str], **kwargs) -> subprocess.CompletedProcess:
        """Run ``argv`` in this host to completion."""
        return subprocess.run(self.argv(argv), **kwargs)


class Network:
    """Hosts on one switch: ``Network(['vision', 'chair', 'laptop'])``, then ``open()``."""

    def __init__(self, names: Sequence[str], tag: Optional[str] = None) -> None:
        tag = tag or f'{os.getpid() % 100000}'
        self.tag = tag
        self.switch = f'hc{tag}sw'
        self.hosts: Dict[str, Host] = {
            n: Host(n, f'hc{tag}{n[:3]}', f'e{tag}{n[0]}', f'{SUBNET}.{i + 1}')
            for i, n in enumerate(names)}

    def __getitem__(self, name: str) -> Host:
        return self.hosts[name]

    def open(self) -> 'Network':
        """Create the switch and every host; NamespaceError with the reason if that fails."""
        missing = [t for t in ('ip', 'nsenter', 'unshare', 'tc') if shutil.which(t) is None]
        if missing:
            raise NamespaceError(f'missing tools: {missing} (apt-get install iproute2 util-linux)')
        if os.geteuid() != 0:
            raise NamespaceError('network namespaces need root (CAP_NET_ADMIN); run as root')
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def _create(self) -> None:
        _ip('netns', 'add', self.switch)
        _ip('-n', self.switch, 'link', 'add', 'br0', 'type', 'bridge')
        _ip('-n', self.switch, 'link', 'set', 'br0', 'up')
        for h in self.hosts.values():
            _ip('netns', 'add', h.netns)
            peer = f's{h.ifname}'
            _ip('link', 'add', h.ifname, 'netns', h.netns, 'type', 'veth',
                'peer', 'name', peer, 'netns', self.switch)
            _ip('-n', self.switch, 'link', 'set', peer, 'master', 'br0', 'up')
            _ip('-n', h.netns, 'link', 'set', 'lo', 'up')
            _ip('-n', h.netns, 'addr', 'add', f'{h.address}/24', 'dev', h.ifname)
            _ip('-n', h.netns, 'link', 'set', h.ifname, 'up')
            # DDS discovery multicasts; with no default route it needs this one (stays on the link)
            _ip('-n', h.netns, 'route', 'add', '224.0.0.0/4', 'dev', h.ifname)
            h.holder = subprocess.Popen(
                ['ip', 'netns', 'exec', h.netns, 'unshare', '--mount', '--propagation', 'private',
                 'sh', '-c', 'mount -t tmpfs -o size=512m tmpfs /dev/shm && echo ready && '
                 'exec sleep infinity'], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                text=True, start_new_session=True)
            if h.holder.stdout.readline().strip() != 'ready':
                raise NamespaceError(f'{h.name}: private /dev/shm failed: '
                                     f'{h.holder.stderr.read().strip()}')

    def link(self, host: str, up: bool) -> None:
        """Plug or unplug ``host``'s cable (its interface up or down)."""
        h = self.hosts[host]
        _ip('-n', h.netns, 'link', 'set', h.ifname, 'up' if up else 'down')
        if up:      # the kernel drops the route with the link
            subprocess.run(['ip', '-n', h.netns, 'route', 'replace', '224.0.0.0/4', 'dev',
                            h.ifname], capture_output=True)

    def limit(self, host: str, mbit: float) -> None:
        """Shape both directions of ``host``'s cable to ``mbit`` Mbit/s (tc htb)."""
        h = self.hosts[host]
        for ns, dev in ((h.netns, h.ifname), (self.switch, f's{h.ifname}')):
            subprocess.run(['tc', '-n', ns, 'qdisc', 'del', 'dev', dev, 'root'],
                           capture_output=True)
            for args in (['qdisc', 'add', 'dev', dev, 'root', 'handle', '1:', 'htb',
                          'default', '10'],
                         ['class', 'add', 'dev', dev, 'parent', '1:', 'classid', '1:10', 'htb',
                          'rate', f'{mbit}mbit', 'ceil', f'{mbit}mbit']):
                proc = subprocess.run(['tc', '-n', ns, *args], capture_output=True, text=True)
                if proc.returncode:
                    raise NamespaceError(f"tc {' '.join(args)}: {proc.stderr.strip()}")

    def bytes_sent(self, host: str) -> Dict[str, int]:
        """tx/rx byte counters of ``host``'s interface."""
        h = self.hosts[host]
        out = subprocess.run(['ip', '-n', h.netns, '-s', '-j', 'link', 'show', h.ifname],
                             capture_output=True, text=True, check=True).stdout
        stats = json.loads(out)[0]['stats64']
        return {'tx': int(stats['tx']['bytes']), 'rx': int(stats['rx']['bytes'])}

    def close(self) -> None:
        """Stop every holder and delete every namespace (also after a partial open)."""
        for h in self.hosts.values():
            if h.holder is not None and h.holder.poll() is None:
                h.holder.kill()
                h.holder.wait()
        for ns in [h.netns for h in self.hosts.values()] + [self.switch]:
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True)

    def __enter__(self) -> 'Network':
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()
