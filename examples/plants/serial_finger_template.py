#!/usr/bin/env python3
"""Template: a real soft finger behind a serial line, as an external plant for softpid.

softpid runs it with ``--plant exec:"python examples/plants/serial_finger_template.py
--port /dev/ttyACM0"`` and speaks its plant protocol (version 1, docs/architecture.md, "plant
protocol") on this script's stdin/stdout, one JSON object per line:

    hello  (this script, first line)   input range in kPa, safe input, ΔR calibration
    reset  {"rest": U | null}          hold U (null: vent) for --settle s, reply sample k = 0
    step   {"k": K, "u": U}            send the pressure command, hold it one sample time,
                                       reply the measured ΔR at t_(K+1) as sample K + 1
    close  {"u": U}                    send U (the safe input), reply bye, exit

Copy this file, then adapt the lines marked ``# LAB:`` (port, baud, the firmware's command and
reply format, the calibration, the input limits).  Run it without hardware first:

    python examples/plants/serial_finger_template.py --dry-run          # a simulated finger
    python examples/plants/check_protocol.py -- \
        python examples/plants/serial_finger_template.py --dry-run

``--dry-run`` replaces the serial port by a fake firmware (FakeFirmware below) that speaks the
same command format and answers with a first-order lag standing in for the finger, so every
line of the adapter except the pyserial calls runs in the test.

Who keeps the sample time (``--timing``)
----------------------------------------
firmware (default, recommended): the microcontroller samples on a hardware timer every ts and
    streams one reply line per tick, numbered.  The pressure command of a step takes effect when
    it arrives (a few ms after the tick that produced the previous sample) and is held until
    the next command.  The adapter only relays: step k writes the command, then reads the next
    tick's line.  Sample instants are as exact as the firmware's timer; if softpid (or this
    adapter) is ever slower than ts, the adapter sees a reply already waiting before it wrote
    the command, or a tick number skipped, and stops the run with an error, because that
    sample would not be the response to the input softpid believes was held.
adapter: the firmware answers each "measure" request at once and the adapter keeps the clock:
    time.monotonic() with absolute deadlines t0 + (k + 1) ts (no drift), a sleep until each
    deadline, then the measurement request.  Simpler firmware, but the sample instants carry
    the operating system's scheduling jitter (typically 0.1-1 ms on a desktop, more under
    load); the worst lateness is logged on stderr at the end.  A step that arrives after its
    own deadline is an error.

Safety: the safe input (``--safe``, default 0 kPa: vented) is sent on close, on end of file on
stdin (softpid crashed or was killed), on SIGTERM and on every error.  softpid kills the
process (SIGKILL) 2 s after a close it does not answer, and nothing runs after SIGKILL, so the
firmware should also vent by itself when no command arrived for a while (a watchdog).
"""

import argparse
import json
import math
import signal
import sys
import time

PROTOCOL = 1

# ------------------------------------------------------------------------------------------
# the firmware's command format                                                    # LAB: all
#   adapter -> firmware   "P <kPa>\n"     set the pressure setpoint now (held until the next P)
#                         "S <ms>\n"      firmware timing: sample every <ms> ms and stream
#                                         "R ..." lines; "S 0\n" stops the stream
#                         "M\n"           adapter timing: measure now, reply one "R ..." line
#   firmware -> adapter   "R <tick> <counts> <kPa>\n"
#                         tick: sample counter (firmware timing), counts: the bend sensor's raw
#                         reading, kPa: the measured chamber pressure
# ------------------------------------------------------------------------------------------


def cmd_pressure(kpa):
    return f"P {kpa:.3f}\n".encode("ascii")          # LAB: command format and resolution


def cmd_stream(period_s):
    return f"S {round(period_s * 1000)}\n".encode("ascii")   # LAB: or your firmware's start


def cmd_measure():
    return b"M\n"                                   # LAB


def parse_reply(raw):
    """(tick, counts, kPa) of one reply line, or ValueError."""
    parts = raw.decode("ascii", errors="replace").split()   # LAB: your reply format
    if len(parts) != 4 or parts[0] != "R":
        raise ValueError(f"unexpected reply {raw!r} from the finger")
    return int(parts[1]), float(parts[2]), float(parts[3])


class Calibration:
    """Bend-sensor counts -> ΔR in cm, linear: ΔR = (counts - offset) / counts_per_cm."""

    def __init__(self, offset, counts_per_cm):
        self.offset, self.counts_per_cm = offset, counts_per_cm

    def cm(self, counts):
        return (counts - self.offset) / self.counts_per_cm

    def counts(self, cm):
        return self.offset + cm * self.counts_per_cm

    def describe(self):
        return (f"ΔR = (counts - {self.offset:g}) / {self.counts_per_cm:g} counts/cm, "
                "linear fit of the bend sensor against the camera-measured ΔR"  # LAB: yours
                )


class AdapterError(Exception):
    """A fault reported to softpid as {"type":"error"}; the safe input is sent first."""


# ------------------------------------------------------------------------------------------
# dry run: a fake firmware speaking the format above, with a first-order lag as the finger
# ------------------------------------------------------------------------------------------
class FakeFirmware:
    """Stands in for pyserial's Serial (write, readline, in_waiting, reset_input_buffer,
    close).  ΔR follows the pressure p through a first-order lag,
        tau dΔR/dt = y_rest + gain p - ΔR,
    integrated exactly for the piecewise-constant setpoint; the measured pressure equals the
    setpoint (an ideal pressure regulator).  With firmware timing the fake runs on virtual
    time: each readline is the next tick, ts after the previous one, so a dry run is as fast as
    softpid.  With adapter timing it runs on the real clock."""

    def __init__(self, timing, calibration, stall_after=None, tau=0.08, gain=0.05,
                 y_rest=-0.1):
        self.timing, self.cal = timing, calibration
        self.tau, self.gain, self.y_rest = tau, gain, y_rest
        self.stall_after = stall_after       # stop replying after this many replies (a test)
        self.replies = 0
        self.setpoint = 0.0
        self.y = y_rest                      # vented finger
        self.period = None                   # streaming period (firmware timing)
        self.tick = 0
        self.clock = time.monotonic()        # adapter timing: time of the last update
        self.out = []                        # reply lines waiting to be read
        self.buf = b""

    def _advance(self, dt):
        target = self.y_rest + self.gain * self.setpoint
        self.y = target + (self.y - target) * math.exp(-dt / self.tau)

    def _catch_up(self):
        now = time.monotonic()
        self._advance(now - self.clock)
        self.clock = now

    def _reply(self):
        counts = round(self.cal.counts(self.y))      # an integer ADC reading
        self.out.append(f"R {self.tick} {counts} {self.setpoint:.3f}\n".encode("ascii"))

    def write(self, data):
        self.buf += data
        while b"\n" in self.buf:
            line, self.buf = self.buf.split(b"\n", 1)
            word, *arg = line.decode("ascii").split()
            if self.timing == "adapter":
                self._catch_up()
            if word == "P":
                self.setpoint = float(arg[0])
            elif word == "S":
                self.period = float(arg[0]) / 1000 or None
            elif word == "M":
                self.tick += 1
                self._reply()
        return len(data)

    @property
    def in_waiting(self):
        return sum(len(x) for x in self.out)

    def reset_input_buffer(self):
        self.out.clear()

    def readline(self):
        if self.stall_after is not None and self.replies >= self.stall_after:
            time.sleep(FAKE_TIMEOUT)         # a finger that went silent: pyserial's timeout
            return b""
        if not self.out and self.timing == "firmware" and self.period:
            self._advance(self.period)       # the next tick of the firmware's timer
            self.tick += 1
            self._reply()
        if not self.out:
            time.sleep(FAKE_TIMEOUT)
            return b""
        self.replies += 1
        return self.out.pop(0)

    def close(self):
        pass


FAKE_TIMEOUT = 0.5   # set from --read-timeout


def open_port(a, cal):
    if a.dry_run:
        global FAKE_TIMEOUT
        FAKE_TIMEOUT = a.read_timeout
        return FakeFirmware(a.timing, cal, stall_after=a.dry_run_stall_after)
    import serial   # pyserial, only needed with hardware: pip install pyserial
    port = serial.Serial(a.port, a.baud, timeout=a.read_timeout)   # LAB: parity, stop bits
    time.sleep(a.boot_wait)          # LAB: many boards reset when the port opens (DTR)
    port.reset_input_buffer()
    return port


# ------------------------------------------------------------------------------------------
# the adapter
# ------------------------------------------------------------------------------------------
class Finger:
    """The finger behind the port, with the protocol's sample clock."""

    def __init__(self, port, a, cal):
        self.port, self.a, self.cal = port, a, cal
        self.ts, self.timing = a.ts, a.timing
        self.k = 0
        self.base_tick = None                # firmware timing: the tick of sample 0
        self.t0 = None                       # adapter timing: the clock at sample 0
        self.worst_late = 0.0

    def start(self):
        """Vent, and start the firmware's sample stream (firmware timing)."""
        self.command(self.a.safe)
        if self.timing == "firmware":
            self.port.write(cmd_stream(self.ts))

    def command(self, kpa):
        kpa = min(max(float(kpa), self.a.min), self.a.max)   # never trust the caller
        self.port.write(cmd_pressure(kpa))

    def stop(self, kpa=None):
        """Send the safe input (default --safe) and stop the stream; never raises (it runs on
        the way out, also after errors)."""
        try:
            self.command(self.a.safe if kpa is None else kpa)
            if self.timing == "firmware":
                self.port.write(cmd_stream(0))
        except Exception as e:  # noqa: BLE001 - the port may be gone already
            print(f"serial finger: could not send the safe input: {e}", file=sys.stderr)

    def read(self, what):
        raw = self.port.readline()
        if not raw.endswith(b"\n"):
            raise AdapterError(f"no reply from the finger within {self.a.read_timeout:g} s "
                               f"({what}, port {self.a.port if not self.a.dry_run else 'dry run'})")
        try:
            return parse_reply(raw)
        except ValueError as e:
            raise AdapterError(str(e)) from None

    def measure(self, what):
        """(tick, ΔR in cm, pressure in kPa) of the next sample."""
        if self.timing == "adapter":
            self.port.write(cmd_measure())
        tick, counts, kpa = self.read(what)
        return tick, self.cal.cm(counts), kpa

    def reset(self, rest):
        """Hold rest (None: vent) for the settle time; time restarts at the next sample."""
        self.command(self.a.safe if rest is None else rest)
        if self.timing == "firmware":
            self.port.reset_input_buffer()             # ticks that piled up since the last run
            for _ in range(round(self.a.settle / self.ts)):    # keep reading the stream
                self.read("settling")
            self.port.reset_input_buffer()
            tick, y, kpa = self.measure("the reset sample")
            self.base_tick = tick
        else:
            time.sleep(self.a.settle)
            tick, y, kpa = self.measure("the reset sample")
            self.t0 = time.monotonic()
        self.k = 0
        return self.sample(0, y, kpa)

    def step(self, k, u):
        if k != self.k:
            raise AdapterError(f"step k = {k}, but the finger is at sample {self.k}")
        if self.timing == "firmware":
            if self.base_tick is None:
                raise AdapterError("step before reset: the sample clock is not started")
            if self.port.in_waiting:
                raise AdapterError(f"step {k} arrived after the firmware's next sample tick "
                                   f"(the loop is slower than ts = {self.ts:g} s)")
            self.command(u)
            tick, y, kpa = self.measure(f"sample {k + 1}")
            if tick != self.base_tick + k + 1:
                raise AdapterError(f"sample {k + 1}: firmware tick {tick}, expected "
                                   f"{self.base_tick + k + 1} (a tick was missed)")
        else:
            if self.t0 is None:
                raise AdapterError("step before reset: the sample clock is not started")
            deadline = self.t0 + (k + 1) * self.ts
            if time.monotonic() >= deadline:
                raise AdapterError(f"step {k} arrived after its sample instant t_{k + 1} "
                                   f"(the loop is slower than ts = {self.ts:g} s)")
            self.command(u)
            time.sleep(max(0.0, deadline - time.monotonic()))
            self.worst_late = max(self.worst_late, time.monotonic() - deadline)
            _, y, kpa = self.measure(f"sample {k + 1}")
        self.k = k + 1
        return self.sample(self.k, y, kpa)

    def sample(self, k, y, kpa):
        msg = {"type": "sample", "k": k, "t": k * self.ts, "y": y}
        msg["channels"] = [kpa] if self.a.pressure_channel else []
        return msg


def hello(a, cal):
    return {
        "type": "hello", "protocol": PROTOCOL,
        "name": "serial-finger" + (" (dry run)" if a.dry_run else ""),   # LAB: your finger
        "ts": a.ts,
        "input": {"min": a.min, "max": a.max, "rate": a.rate, "safe": a.safe, "unit": "kPa"},
        "output": {"unit": "cm", "calibration": cal.describe()},
        "channels": ["p_kPa"] if a.pressure_channel else [],
        # a real finger is not; nor is the dry run: a reset settles from wherever the last run
        # left the lag, so a second run starts a few ulps (or more) apart
        "reproducible": False,
    }


def send(obj):
    sys.stdout.write(json.dumps(obj, allow_nan=False, separators=(",", ":")) + "\n")
    sys.stdout.flush()


def number(msg, key, allow_null=False):
    v = msg.get(key, "missing")
    if v is None and allow_null:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise AdapterError(f"`{msg.get('type')}`: `{key}` must be a finite number, found {v!r}")
    return float(v)


def serve(finger):
    """Answer softpid until close (returns its u) or end of file (returns None)."""
    for line in sys.stdin:
        try:
            msg = json.loads(line, parse_constant=lambda c: float("nan"))
        except ValueError:
            msg = None
        if not isinstance(msg, dict):
            raise AdapterError(f"malformed line from softpid: {line.strip()[:80]!r}")
        kind = msg.get("type")
        if kind == "reset":
            send(finger.reset(number(msg, "rest", allow_null=True)))
        elif kind == "step":
            k = msg.get("k")
            if isinstance(k, bool) or not isinstance(k, int):
                raise AdapterError(f"`step`: `k` must be an integer, found {k!r}")
            send(finger.step(k, number(msg, "u")))
        elif kind == "close":
            return number(msg, "u") if "u" in msg else finger.a.safe
        else:
            raise AdapterError(f"unknown message type {kind!r} from softpid")
    return None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--port", default="/dev/ttyACM0", help="serial port")      # LAB
    ap.add_argument("--baud", type=int, default=115200)                        # LAB
    ap.add_argument("--boot-wait", type=float, default=2.0,
                    help="s to wait after opening the port (board reset on open)")  # LAB
    ap.add_argument("--ts", type=float, default=0.01, help="sample time, s")
    ap.add_argument("--timing", choices=["firmware", "adapter"], default="firmware",
                    help="who keeps the sample time (see the module docstring)")
    ap.add_argument("--min", type=float, default=0.0, help="lowest pressure, kPa")   # LAB
    ap.add_argument("--max", type=float, default=60.0, help="highest pressure, kPa")  # LAB
    ap.add_argument("--rate", type=float, default=None,
                    help="largest pressure slope, kPa/s (softpid limits it)")        # LAB
    ap.add_argument("--safe", type=float, default=0.0,
                    help="safe input, kPa (default 0: vented)")                      # LAB
    ap.add_argument("--settle", type=float, default=3.0,
                    help="s held at the rest input on reset (the finger's settle time)")  # LAB
    ap.add_argument("--read-timeout", type=float, default=0.5,
                    help="s to wait for each reply of the finger (below softpid's 5 s)")
    ap.add_argument("--counts-offset", type=float, default=512.0,
                    help="sensor counts at ΔR = 0")                                  # LAB
    ap.add_argument("--counts-per-cm", type=float, default=200.0,
                    help="sensor counts per cm of ΔR")                               # LAB
    ap.add_argument("--no-pressure-channel", dest="pressure_channel", action="store_false",
                    help="do not report the measured pressure as a channel")
    ap.add_argument("--dry-run", action="store_true",
                    help="no hardware: a fake firmware with a first-order lag finger")
    ap.add_argument("--dry-run-stall-after", type=int, default=None, metavar="N",
                    help="dry run: the fake finger goes silent after N replies (tests the "
                         "read timeout)")
    a = ap.parse_args(argv)
    if not (a.min <= a.safe <= a.max):
        ap.error("--safe must lie in [--min, --max]")
    if a.read_timeout <= a.ts:
        ap.error("--read-timeout must exceed --ts")

    cal = Calibration(a.counts_offset, a.counts_per_cm)
    finger = None

    def on_sigterm(signum, frame):
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, on_sigterm)
    try:
        port = open_port(a, cal)
        finger = Finger(port, a, cal)
        finger.start()                               # vented, stream running
        send(hello(a, cal))
        close_u = serve(finger)
        if close_u is None:                           # end of file: softpid is gone
            print("serial finger: end of file on stdin, venting", file=sys.stderr)
            finger.stop()
        else:
            finger.stop(close_u)
            send({"type": "bye"})
        return 0
    except AdapterError as e:
        if finger is not None:
            finger.stop()
        print(f"serial finger: {e}", file=sys.stderr)
        send({"type": "error", "message": str(e)})
        return 2
    except BaseException as e:  # noqa: BLE001 - SIGTERM, Ctrl-C, a bug: vent, then report
        if finger is not None:
            finger.stop()
        if isinstance(e, SystemExit):
            return e.code
        print(f"serial finger: {type(e).__name__}: {e}", file=sys.stderr)
        try:
            send({"type": "error", "message": f"serial finger: {type(e).__name__}: {e}"})
        except OSError:
            pass
        return 1
    finally:
        if finger is not None:
            if a.timing == "adapter" and finger.worst_late > 0:
                print(f"serial finger: worst sample lateness {1000 * finger.worst_late:.2f} ms",
                      file=sys.stderr)
            try:
                finger.port.close()
            except Exception:  # noqa: BLE001
                pass


if __name__ == "__main__":
    sys.exit(main())
