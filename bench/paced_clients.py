#!/usr/bin/python3
"""Paced keep-alive clients for bench/server_load.sh: N connections, each sending GET PATH every
PERIOD seconds (the next request waits for the answer), for SECONDS; prints one RESULT line
(requests, non-2xx, latency p50/p99/max, timeouts) like bench/server_load.lua. Unlike wrk (each
connection sends its next request the moment an answer arrives, so the load generator competes
with the server for the 2 cores at full speed), this is the load of N users or scripts polling
their jobs.

    bench/paced_clients.py PORT PATH [clients=64] [period=0.05] [seconds=10] [timeout=2]
"""
import asyncio
import sys
import time


async def client(port, path, period, deadline, timeout, lat, errors):
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    req = ("GET %s HTTP/1.1\r\nHost: 127.0.0.1:%d\r\n\r\n" % (path, port)).encode()
    nxt = time.monotonic()
    while time.monotonic() < deadline:
        t0 = time.monotonic()
        try:
            writer.write(req)
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), timeout)
            length = 0
            for line in head.split(b"\r\n"):
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            await asyncio.wait_for(reader.readexactly(length), timeout)
            lat.append(time.monotonic() - t0)
            if not head.startswith(b"HTTP/1.1 2"):
                errors["non2xx"] += 1
            if b"connection: close" in head.lower():
                writer.close()
                reader, writer = await asyncio.open_connection("127.0.0.1", port)
        except (asyncio.TimeoutError, asyncio.IncompleteReadError, ConnectionError):
            errors["timeouts"] += 1
            writer.close()
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
        nxt += period
        await asyncio.sleep(max(0.0, nxt - time.monotonic()))
    writer.close()


async def main():
    port, path = int(sys.argv[1]), sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 64
    period = float(sys.argv[4]) if len(sys.argv) > 4 else 0.05
    secs = float(sys.argv[5]) if len(sys.argv) > 5 else 10
    timeout = float(sys.argv[6]) if len(sys.argv) > 6 else 2
    lat, errors = [], {"non2xx": 0, "timeouts": 0}
    deadline = time.monotonic() + secs
    await asyncio.gather(*[client(port, path, period, deadline, timeout, lat, errors) for _ in range(n)])
    lat.sort()
    pct = lambda q: 1000 * lat[min(len(lat) - 1, int(q * len(lat)))] if lat else float("nan")
    print("RESULT requests=%d non2xx=%d p50_ms=%.2f p99_ms=%.2f max_ms=%.2f timeouts=%d" %
          (len(lat), errors["non2xx"], pct(0.5), pct(0.99), 1000 * lat[-1] if lat else float("nan"), errors["timeouts"]))


asyncio.run(main())
