"""Perception test fixtures: a ROS domain that no other running graph is using.

The shared ``domain_id`` fixture spreads concurrent pytest sessions by pid but cannot see
other sessions' graphs; two graphs on one domain exchange messages (observed: a peer received
another session's sync-mode sim). Here a candidate domain is skipped while any UDP port of its
FastDDS range (7400 + 250 * domain, + 250) is bound on this machine.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path

import pytest

_UDP_TABLES = (Path("/proc/net/udp"), Path("/proc/net/udp6"))
# Domains 100..199 like the shared fixture, from a different pid-derived offset.
_candidates = itertools.count((os.getpid() * 13) % 100)


def bound_udp_ports() -> set[int]:
    ports = set()
    for table in _UDP_TABLES:
        if table.exists():
            for line in table.read_text().splitlines()[1:]:
                local = line.split()[1]
                ports.add(int(local.rsplit(":", 1)[1], 16))
    return ports


def domain_in_use(domain: int, ports: set[int]) -> bool:
    base = 7400 + 250 * domain
    return any(base <= port < base + 250 for port in ports)


@pytest.fixture
def domain_id() -> int:
    ports = bound_udp_ports()
    for _ in range(100):
        candidate = 100 + next(_candidates) % 100
        if not domain_in_use(candidate, ports):
            return candidate
    pytest.skip("every test ROS domain 100..199 is in use")
