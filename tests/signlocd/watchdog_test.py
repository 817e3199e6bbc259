#!/usr/bin/env python3
"""signlocd's systemd watchdog through systemd's own sd_notify protocol: a datagram socket at
$NOTIFY_SOCKET receives "READY=1", then "WATCHDOG=1" at least every WATCHDOG_USEC while the
daemon is healthy; a stopped main loop (SIGSTOP) sends nothing, so systemd's watchdog would
expire and restart it; after SIGCONT the pings resume; SIGTERM sends "STOPPING=1", exit 0.

    watchdog_test.py SIGNLOCD WORKDIR     (env EMULATOR: space-separated command, may be empty)
"""
import os
import signal
import socket
import subprocess
import sys
import time

WATCHDOG_USEC = 500_000


def main():
    daemon, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    config = os.path.join(work, "watchdog.yaml")
    with open(config, "w") as f:
        f.write("camera: {backend: none}\n"
                "encoders:\n  - {name: left, backend: none, line_a: 0, line_b: 1}\n"
                "status_period_s: 0.2\n")
    path = os.path.join(work, "notify.sock")
    if os.path.exists(path):
        os.unlink(path)
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(path)
    env = dict(os.environ, NOTIFY_SOCKET=path, WATCHDOG_USEC=str(WATCHDOG_USEC))
    env.pop("WATCHDOG_PID", None)
    cmd = os.environ.get("EMULATOR", "").split() + [daemon, "--config", config]
    out = open(os.path.join(work, "watchdog.out"), "w")
    proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)
    events = []  # (monotonic s, message)

    def collect(seconds):
        end = time.monotonic() + seconds
        while True:
            left = end - time.monotonic()
            if left <= 0:
                return
            sock.settimeout(left)
            try:
                data = sock.recv(4096)
            except socket.timeout:
                return
            for line in data.decode().splitlines():
                events.append((time.monotonic(), line))

    fail = []

    def check(name, ok):
        print(("ok   " if ok else "FAIL ") + name)
        if not ok:
            fail.append(name)

    def pings(t0, t1):
        return [t for t, m in events if m == "WATCHDOG=1" and t0 <= t < t1]

    def max_gap(times, t0, t1):
        edges = [t0] + times + [t1]
        return max(b - a for a, b in zip(edges, edges[1:]))

    # Start-up (ASan builds and emulators are slow): wait for READY=1.
    deadline = time.monotonic() + 30
    while not any(m == "READY=1" for _, m in events) and time.monotonic() < deadline:
        collect(0.2)
    check("READY=1 received", any(m == "READY=1" for _, m in events))
    t_healthy = time.monotonic()
    collect(2.0)
    t_stop = time.monotonic()
    healthy = pings(t_healthy, t_stop)
    gap = max_gap(healthy, t_healthy, t_stop)
    check("healthy: %d pings in 2 s, longest gap %.3f s < WATCHDOG_USEC %.3f s"
          % (len(healthy), gap, WATCHDOG_USEC / 1e6), len(healthy) >= 4 and gap < WATCHDOG_USEC / 1e6)

    proc.send_signal(signal.SIGSTOP)
    collect(1.5)
    t_cont = time.monotonic()
    stopped = pings(t_stop + 0.05, t_cont)  # a datagram already in flight may land just after
    check("stopped main loop (SIGSTOP): %d pings in 1.5 s (the watchdog expires)" % len(stopped),
          len(stopped) == 0)
    proc.send_signal(signal.SIGCONT)
    collect(1.5)
    resumed = pings(t_cont, time.monotonic())
    check("after SIGCONT: %d pings in 1.5 s" % len(resumed), len(resumed) >= 2)

    proc.send_signal(signal.SIGTERM)
    try:
        rc = proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        rc = -1
    collect(0.3)
    check("SIGTERM: exit 0 (got %d)" % rc, rc == 0)
    check("STOPPING=1 received", any(m == "STOPPING=1" for _, m in events))
    out.close()
    with open(os.path.join(work, "watchdog.out")) as f:
        text = f.read()
    check("start-up names the watchdog", "service: watchdog every 500 ms" in text)
    check("status line counts the pings", "| watchdog pings=" in text)
    if fail:
        print("--- daemon output\n" + text)
        sys.exit(1)


if __name__ == "__main__":
    main()
