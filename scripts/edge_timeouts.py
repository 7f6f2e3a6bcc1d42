#!/usr/bin/env python3
"""Measures the HTTP edge of a running server over raw sockets: when an
idle keep-alive connection is closed, when a slow header sender (a byte
every 200 ms) and a silent connection are cut, how fast a declared body
over the limit is refused (and whether `100 Continue` came first), and
what a request with 1,000 headers gets back.

    python3 scripts/edge_timeouts.py PORT
(start the server with e.g. --header-read-timeout-seconds 2 --idle-timeout-seconds 5)
"""
import socket
import sys
import threading
import time

port = int(sys.argv[1])


def conn():
    s = socket.create_connection(("127.0.0.1", port))
    s.settimeout(120)
    return s


def closed_after(s):
    start = time.monotonic()
    try:
        while s.recv(4096):
            pass
    except OSError:
        pass
    return time.monotonic() - start


def head(s):
    data = b""
    while b"\r\n\r\n" not in data:
        chunk = s.recv(4096)
        if not chunk:
            break
        data += chunk
    return data


s = conn()
s.sendall(b"GET /livez HTTP/1.1\r\nhost: x\r\n\r\n")
head(s)
print(f"idle keep-alive connection closed after {closed_after(s):.2f} s")

s = conn()
s.sendall(b"GET /livez HTTP/1.1\r\nhost: x\r\nx-slow: ")
stop = threading.Event()


def drip():
    while not stop.is_set():
        try:
            s.send(b"x")
        except OSError:
            return
        time.sleep(0.2)


threading.Thread(target=drip, daemon=True).start()
print(f"slow header sender (1 byte / 200 ms) cut after {closed_after(s):.2f} s")
stop.set()

s = conn()
print(f"silent connection cut after {closed_after(s):.2f} s")

s = conn()
start = time.monotonic()
s.sendall(b"POST /v1/terrains HTTP/1.1\r\nhost: x\r\ncontent-type: text/plain\r\n"
          b"content-length: 17825792\r\nexpect: 100-continue\r\n\r\n")
first = head(s).split(b"\r\n", 1)[0].decode()
print(f"declared 17 MiB body: first answer {first!r} after {1000 * (time.monotonic() - start):.1f} ms")

s = conn()
s.sendall(b"GET /livez HTTP/1.1\r\nhost: x\r\n" + b"".join(b"x-h%d: v\r\n" % i for i in range(1000)) + b"\r\n")
answer = head(s).decode()
lines = answer.split("\r\n")
ctype = next((line for line in lines if line.lower().startswith("content-type")), "no content-type")
rid = next((line for line in lines if line.lower().startswith("x-request-id")), "no x-request-id")
print(f"1,000 headers: {lines[0]!r}, {ctype}, {rid}")
