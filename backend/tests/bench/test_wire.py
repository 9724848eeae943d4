"""The load test's wire clock reads a tcpdump capture correctly.

Why: its figures are the ones bench/RESULTS.md §12 holds the 200-participant targets to, so
the pcap reading (packet stamps, which answer belongs to which request, which template a
path is) must be right. The capture here is built byte by byte as tcpdump writes one on the
loopback (pcap, Ethernet link type, IPv4, TCP).
"""

from __future__ import annotations

import struct
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "bench"))

from loadtest.wire import read  # after the bench directory is on the path

PORT, CLIENT, OTHER = 8000, 50001, 50002
TEMPLATES = ["GET /api/session", "GET /api/session/jobs/{id}", "POST /api/session/jobs"]


def packet(stamp: float, source: int, dest: int, payload: bytes, seq: int | None = None) -> bytes:
    seq = round(stamp * 1000) if seq is None else seq  # each segment its own, unless resent
    tcp = struct.pack(">HHIIBBHHH", source, dest, seq, 0, 5 << 4, 0x18, 65535, 0, 0) + payload
    home = b"\x7f\0\0\1"
    ip = struct.pack(">BBHHHBBH4s4s", 0x45, 0, 20 + len(tcp), 0, 0, 64, 6, 0, home, home)
    frame = b"\0" * 12 + b"\x08\x00" + ip + tcp + b"\0" * 6  # padded, as some links do
    sec, usec = int(stamp), round((stamp - int(stamp)) * 1e6)
    return struct.pack("<IIII", sec, usec, len(frame), len(frame)) + frame


def capture(path: Path, packets: list[bytes]) -> Path:
    header = struct.pack("<IHHiIII", 0xA1B2C3D4, 2, 4, 0, 0, 256, 1)
    path.write_bytes(header + b"".join(packets))
    return path


def test_each_request_runs_to_its_answers_last_packet(tmp_path) -> None:
    pcap = capture(
        tmp_path / "wire.pcap",
        [
            packet(10.000, CLIENT, PORT, b"GET /api/session HTTP/1.1\r\nHost: x\r\n\r\n"),
            packet(10.003, PORT, CLIENT, b"HTTP/1.1 200 OK\r\n\r\n"),  # headers …
            packet(10.004, PORT, CLIENT, b'{"phase": "task"}'),  # … then the body
            # Another connection, interleaved; a job id in the path.
            packet(10.001, OTHER, PORT, b"GET /api/session/jobs/ab12?x=1 HTTP/1.1\r\n\r\n"),
            packet(10.051, PORT, OTHER, b"HTTP/1.1 200 OK\r\n\r\n{}"),
            # The same connection's next request, its body in a packet of its own, its first
            # segment sent twice (a TCP retransmit: the same sequence number).
            packet(11.000, CLIENT, PORT, b"POST /api/session/jobs HTTP/1.1\r\n\r\n", seq=7),
            packet(11.010, CLIENT, PORT, b"POST /api/session/jobs HTTP/1.1\r\n\r\n", seq=7),
            packet(11.001, CLIENT, PORT, b'{"item": "torch"}'),
            packet(11.020, PORT, CLIENT, b"HTTP/1.1 200 OK\r\n\r\n{}"),
            # A request the capture holds no answer to, and one to no known endpoint.
            packet(12.000, OTHER, PORT, b"GET /api/session HTTP/1.1\r\n\r\n"),
            packet(12.500, CLIENT, PORT, b"GET /somewhere HTTP/1.1\r\n\r\n"),
            packet(12.600, PORT, CLIENT, b"HTTP/1.1 404 Not Found\r\n\r\n"),
        ],
    )
    got = read(pcap, PORT, TEMPLATES)
    assert sorted(got.by_endpoint) == sorted(TEMPLATES)
    assert got.by_endpoint["GET /api/session"] == [pytest.approx(0.004)]
    assert got.by_endpoint["GET /api/session/jobs/{id}"] == [pytest.approx(0.050)]
    assert got.by_endpoint["POST /api/session/jobs"] == [pytest.approx(0.020)]
    assert got.unmatched == 1
