#!/usr/bin/env python3
"""Host side of the PL061 encoder VM test: drives the PL061 input lines of an aarch64 `-M virt`
guest through QEMU's qtest socket with a known encoder sequence (both directions, with contact
bounces), then compares the guest's decoded counts with the ones this script expects.

usage: pl061_drive.py QTEST_SOCK QMP_SOCK SERIAL_LOG
Lines (see tests/vm/vm_probe_encoders.cpp): left A/B = 0/1, right A/B = 4/5, pulse/dir = 6/7,
line 2 = end of sequence. Exit 0 when every count is exact.
"""
import json
import os
import re
import socket
import sys
import time

qtest_path, qmp_path, log_path = sys.argv[1:4]
# Pause after the guest acknowledged an edge. Every edge waits for the guest's "EDGES n" line
# (ACK_TIMEOUT_S at most): under TCG on a loaded machine the vCPU may not run for tens of ms, and
# two edges of one line that reach the emulated interrupt path together are merged by it.
GAP_S = float(os.environ.get("SIGNLOC_PL061_GAP_S", "0.002"))
ACK = os.environ.get("SIGNLOC_PL061_ACK", "1") == "1"
ACK_TIMEOUT_S = 3.0


def wait_for(pred, timeout_s, what):
    t0 = time.time()
    while not pred():
        if time.time() - t0 > timeout_s:
            sys.exit(f"pl061_drive: timed out waiting for {what}")
        time.sleep(0.05)


def log_text():
    try:
        with open(log_path, errors="replace") as f:
            return f.read()
    except FileNotFoundError:
        return ""


def find_pl061():
    """QOM path of the PL061 (its index under /machine/unattached changes with -smp etc.)."""
    s = socket.socket(socket.AF_UNIX)
    s.connect(qmp_path)
    f = s.makefile("rw")
    f.readline()

    def cmd(c, **a):
        f.write(json.dumps({"execute": c, "arguments": a}) + "\n")
        f.flush()
        while True:
            r = json.loads(f.readline())
            if "return" in r or "error" in r:
                return r

    cmd("qmp_capabilities")
    paths = ["/machine/unattached/" + d["name"] for d in cmd("qom-list", path="/machine/unattached")["return"]
             if d["type"] == "child<pl061>"]
    s.close()
    if not paths:
        sys.exit("pl061_drive: no pl061 device in the QOM tree")
    return paths[0]


wait_for(lambda: os.path.exists(qmp_path) and os.path.exists(qtest_path), 30, "QEMU sockets")
pl061 = find_pl061()
qt = socket.socket(socket.AF_UNIX)
qt.connect(qtest_path)
qf = qt.makefile("rw")


class Acks:
    """Follows the serial log for the guest's 'EDGES n' lines."""

    def __init__(self):
        self.f = None
        self.buf = ""
        self.seen = 0
        self.sent = 0
        self.missing = 0

    def poll(self):
        if self.f is None:
            if not os.path.exists(log_path):
                return
            self.f = open(log_path, errors="replace")
        self.buf += self.f.read()
        lines = self.buf.split("\n")
        self.buf = lines.pop()
        for ln in lines:
            m = re.match(r"EDGES (\d+)", ln.strip())
            if m:
                self.seen = max(self.seen, int(m.group(1)))

    def wait(self):
        t0 = time.time()
        while True:
            self.poll()
            if self.seen >= self.sent:
                return
            if time.time() - t0 > ACK_TIMEOUT_S:
                self.missing += 1
                return
            time.sleep(0.001)


acks = Acks()


def drive(line, level, gap=GAP_S, counted=True):
    qf.write(f"set_irq_in {pl061} unnamed-gpio-in {line} {level}\n")
    qf.flush()
    reply = qf.readline().strip()
    if reply != "OK":
        sys.exit(f"pl061_drive: qtest replied '{reply}' to line {line} -> {level}")
    if counted:
        acks.sent += 1
        if ACK:
            acks.wait()
    time.sleep(gap)


for line in (0, 1, 2, 4, 5, 6, 7):  # known initial levels before the guest reads them
    drive(line, 0, 0, counted=False)

# ---- the sequence and an independent model of what a correct 4x decoder must count ----------
FORWARD = [(0, 1), (1, 1), (0, 0), (1, 0)]   # (channel, level): AB 00 -> 10 -> 11 -> 01 -> 00
BACKWARD = [(1, 1), (0, 1), (1, 0), (0, 0)]
BOUNCE_A = [(0, 1), (0, 0)]                  # contact bounce on A from 00: +1 then -1


def quadrature_program(parts):
    steps = []
    for kind, n in parts:
        steps += {"fwd": FORWARD, "bwd": BACKWARD, "bounce": BOUNCE_A}[kind] * n
    return steps


def model_quadrature(steps):
    forward_next = {0b00: 0b10, 0b10: 0b11, 0b11: 0b01, 0b01: 0b00}
    state, ticks, reversals, last_dir = 0, 0, 0, 0
    for ch, level in steps:
        bit = 2 if ch == 0 else 1
        nxt = (state | bit) if level else (state & ~bit & 3)
        d = 1 if forward_next[state] == nxt else -1 if forward_next[nxt] == state else 0
        assert d != 0, "the program itself must only contain valid transitions"
        if last_dir and d != last_dir:
            reversals += 1
        last_dir, ticks, state = d, ticks + d, nxt
    return {"ticks": ticks, "edges": len(steps), "glitches": 0, "reversals": reversals}


left = quadrature_program([("fwd", 10), ("bounce", 1), ("fwd", 2), ("bwd", 4), ("bounce", 2)])
right = quadrature_program([("bwd", 6), ("bounce", 1), ("fwd", 2)])
expected = {"left": model_quadrature(left), "right": model_quadrature(right)}

# pulse+direction: both pulse edges count; direction high = forward.
pulse_program = [("dir", 1)] + [("pulse", 1), ("pulse", 0)] * 5 + [("dir", 0)] + [("pulse", 1), ("pulse", 0)] * 3
expected["pulse"] = {"ticks": 2 * 5 - 2 * 3, "edges": 16, "glitches": 0, "reversals": 1}

wait_for(lambda: "GPIO_READY" in log_text(), 150, "GPIO_READY from the guest")
t0 = time.time()
# Interleave the two wheels edge by edge, as a driving robot would.
pins = {"left": (0, 1), "right": (4, 5)}
for i in range(max(len(left), len(right))):
    for name, prog in (("left", left), ("right", right)):
        if i < len(prog):
            ch, level = prog[i]
            drive(pins[name][ch], level)
for what, level in pulse_program:
    drive(6 if what == "pulse" else 7, level)
edges_sent = len(left) + len(right) + len(pulse_program)
drive_s = time.time() - t0
drive(2, 1, counted=False)  # end of sequence
print(f"pl061_drive: {edges_sent} edges in {drive_s:.2f} s ({'each acknowledged' if ACK else 'no acks'}"
      f" + {GAP_S * 1000:.0f} ms) via {pl061}; edges without acknowledgement: {acks.missing}")

wait_for(lambda: "GPIOTEST" in log_text(), 60, "the guest's result")
text = log_text().replace("\r", "")
ok = True
for name, want in expected.items():
    m = re.search(rf"^ENCODER {name} ticks=(-?\d+) edges=(\d+) glitches=(\d+) reversals=(\d+)", text, re.M)
    if not m:
        print(f"FAIL {name}: no ENCODER line from the guest")
        ok = False
        continue
    got = dict(zip(("ticks", "edges", "glitches", "reversals"), map(int, m.groups())))
    exact = got == want
    ok &= exact
    print(f"{'ok  ' if exact else 'FAIL'} {name}: expected {want} got {got}")
    print(f"FIGURE encoder_tick_error {name} expected_ticks={want['ticks']} got_ticks={got['ticks']} "
          f"error_ticks={got['ticks'] - want['ticks']} lost_edges={want['edges'] - got['edges']}")
sys.exit(0 if ok else 1)
