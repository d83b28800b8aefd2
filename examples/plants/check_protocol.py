#!/usr/bin/env python3
"""Check an external plant against softpid's plant protocol, without softpid.

Starts the adapter command as a subprocess and plays softpid's side of the protocol
(docs/architecture.md, "plant protocol"): waits for the hello, checks it, sends a reset, a
sequence of steps and a close, and checks every reply (type, k, t = k * ts, finite y, one
channel value per channel name, nothing but protocol lines on stdout).  Every wait is bounded
like softpid's: hello and reset 60 s, each step 5 s (--step-timeout), exit 2 s after close.
Then, by default, a second short session checks that the adapter exits on end of file on
stdin, and, for a plant that declares itself reproducible, that a second reset replays the
same samples bit for bit.

The inputs are a built-in PRBS between 25 % and 75 % of the declared input range, or the u
column of a CSV (--inputs).  Dataset files that log "row k holds y(t_k) and the input held
during (t_{k-1}, t_k]" (softpid's --held-before, the reference records) need --held-before:
the input sent at step k (held from t_k to t_{k+1}) is then the file's u at row k + 1.
--compare CSV computes the fit of the plant's y against the file's y,
    fit = 100 (1 - ||y - y_ref|| / ||y_ref - mean(y_ref)||),
over the whole record and over t >= --fit-from.

Usage:
    python examples/plants/check_protocol.py [options] -- COMMAND [ARGS...]
Examples:
    python examples/plants/check_protocol.py \\
        --inputs tests/data/reference/finger/prbs_seed1.csv --held-before \\
        --compare tests/data/reference/finger/prbs_seed1.csv \\
        -- python3 examples/plants/pybullet_finger.py
    python examples/plants/check_protocol.py --steps 300 \\
        -- python3 examples/plants/serial_finger_template.py --dry-run

Exit status 0 when every check passed (and the fit target, if any, was met), 1 otherwise.
Uses only the Python standard library.
"""

import argparse
import collections
import csv
import json
import math
import queue
import random
import subprocess
import sys
import threading
import time

START_TIMEOUT = 60.0
EXIT_WAIT = 2.0
TIMEOUT = object()   # Plant.next_line: nothing within the wait


class ProtocolFault(Exception):
    """A violation of the protocol by the plant (one sentence)."""


class Plant:
    """The adapter process, with bounded reads of its stdout lines."""

    def __init__(self, command, show_stderr):
        self.command = command
        self.proc = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, encoding="utf-8",
                                     bufsize=1)
        self.lines = queue.Queue()
        self.stderr_tail = collections.deque(maxlen=20)
        self.show_stderr = show_stderr
        threading.Thread(target=self._pump_stdout, daemon=True).start()
        self.stderr_thread = threading.Thread(target=self._pump_stderr, daemon=True)
        self.stderr_thread.start()

    def _pump_stdout(self):
        for line in self.proc.stdout:
            self.lines.put(line)
        self.lines.put(None)   # end of file

    def _pump_stderr(self):
        for line in self.proc.stderr:
            self.stderr_tail.append(line.rstrip("\n"))
            if self.show_stderr:
                sys.stderr.write(f"  [plant stderr] {line}")

    def send(self, obj):
        try:
            self.proc.stdin.write(json.dumps(obj) + "\n")
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError) as e:
            raise ProtocolFault(f"cannot write to the plant ({e}); it exited with "
                                f"{self.proc.poll()}") from e

    def next_line(self, timeout):
        """The next raw stdout line, None at end of file, or TIMEOUT."""
        try:
            return self.lines.get(timeout=timeout)
        except queue.Empty:
            return TIMEOUT

    def read(self, timeout, what):
        """The next stdout line as a protocol message, within timeout seconds."""
        line = self.next_line(timeout)
        if line is TIMEOUT:
            raise ProtocolFault(f"no {what} within {timeout:g} s")
        if line is None:
            self.wait_exit(EXIT_WAIT)
            raise ProtocolFault(f"the plant closed its stdout (exit status "
                                f"{self.proc.returncode}) while softpid waited for {what}")
        msg = parse_line(line, what)
        if msg["type"] == "error":
            raise ProtocolFault(f"the plant reported an error while softpid waited for {what}:"
                                f" {msg.get('message')!r}")
        return msg

    def close_stdin(self):
        try:
            self.proc.stdin.close()
        except OSError:
            pass

    def wait_exit(self, timeout):
        """Exit status, or None after killing a process that did not exit in time."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None

    def kill(self):
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def parse_line(line, what):
    """A stdout line as a protocol message (a JSON object with a string `type`)."""
    if not line.endswith("\n"):
        raise ProtocolFault(f"unterminated line while waiting for {what}: {line!r}")
    try:
        msg = json.loads(line, parse_constant=_refuse_constant)
    except ValueError as e:
        raise ProtocolFault(f"malformed line while waiting for {what} ({e}): "
                            f"{line.rstrip()[:120]!r}") from None
    if not isinstance(msg, dict) or not isinstance(msg.get("type"), str):
        raise ProtocolFault(f"not a protocol message while waiting for {what}: "
                            f"{line.rstrip()[:120]!r}")
    return msg


def _refuse_constant(name):
    raise ValueError(f"{name} is not JSON")


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def check_hello(msg):
    """The hello's fields, or ProtocolFault; returns (ts, min, max, rate, safe, channels)."""
    if msg.get("type") != "hello":
        raise ProtocolFault(f"the first line is not a hello but {msg.get('type')!r}")
    if msg.get("protocol") != 1:
        raise ProtocolFault(f"hello: protocol {msg.get('protocol')!r}, expected 1")
    if not isinstance(msg.get("name"), str) or not msg["name"]:
        raise ProtocolFault("hello: `name` must be a non-empty string")
    ts = msg.get("ts")
    if not is_number(ts) or ts <= 0:
        raise ProtocolFault(f"hello: `ts` must be a positive number, found {ts!r}")
    inp = msg.get("input")
    if not isinstance(inp, dict):
        raise ProtocolFault("hello: `input` must be an object")
    lo, hi = inp.get("min"), inp.get("max")
    if not (is_number(lo) and is_number(hi) and lo < hi):
        raise ProtocolFault(f"hello: input.min < input.max required, found {lo!r}, {hi!r}")
    rate, safe = inp.get("rate"), inp.get("safe")
    if rate is not None and not (is_number(rate) and rate > 0):
        raise ProtocolFault(f"hello: input.rate must be null or positive, found {rate!r}")
    if safe is not None and not (is_number(safe) and lo <= safe <= hi):
        raise ProtocolFault(f"hello: input.safe must be null or in [min, max], found {safe!r}")
    if inp.get("unit") is not None and not isinstance(inp["unit"], str):
        raise ProtocolFault("hello: input.unit must be a string")
    out = msg.get("output", {})
    if not isinstance(out, dict):
        raise ProtocolFault("hello: `output` must be an object")
    for key in ("unit", "calibration"):
        if out.get(key) is not None and not isinstance(out[key], str):
            raise ProtocolFault(f"hello: output.{key} must be a string")
    channels = msg.get("channels", [])
    if not isinstance(channels, list) or not all(isinstance(c, str) for c in channels):
        raise ProtocolFault("hello: `channels` must be a list of names")
    if not isinstance(msg.get("reproducible", False), bool):
        raise ProtocolFault("hello: `reproducible` must be true or false")
    if not isinstance(msg.get("tip_force", False), bool):
        raise ProtocolFault("hello: `tip_force` must be true or false")
    return ts, lo, hi, rate, safe, channels


def check_sample(msg, k, ts, n_channels):
    """(t, y, channels) of a sample reply that must carry index k."""
    if msg.get("type") != "sample":
        raise ProtocolFault(f"expected sample {k}, got a {msg.get('type')!r} message")
    if msg.get("k") != k or isinstance(msg.get("k"), bool):
        raise ProtocolFault(f"expected sample k = {k}, got k = {msg.get('k')!r}")
    t, y = msg.get("t"), msg.get("y")
    if not is_number(t) or abs(t - k * ts) > 1e-9 * max(1.0, k * ts):
        raise ProtocolFault(f"sample {k}: t = {t!r}, expected {k * ts!r}")
    if not is_number(y):
        raise ProtocolFault(f"sample {k}: y = {y!r} is not a finite number")
    ch = msg.get("channels", [])
    if not isinstance(ch, list) or len(ch) != n_channels:
        raise ProtocolFault(f"sample {k}: {len(ch) if isinstance(ch, list) else ch!r} "
                            f"channel values for {n_channels} channel names")
    if not all(is_number(c) for c in ch):
        raise ProtocolFault(f"sample {k}: a channel value is not a finite number")
    return t, y, ch


def read_csv_columns(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        raise SystemExit(f"{path}: no rows")
    return {key: [float(r[key]) for r in rows] for key in rows[0]}


def prbs_inputs(n, lo, hi, seed=1, hold=10):
    """A reproducible binary sequence between 25 % and 75 % of [lo, hi], new level every
    `hold` steps."""
    rng = random.Random(seed)
    a, b = lo + 0.25 * (hi - lo), lo + 0.75 * (hi - lo)
    out = []
    while len(out) < n:
        out.extend([b if rng.random() < 0.5 else a] * hold)
    return out[:n]


def limit(u, prev, lo, hi, rate, ts):
    """softpid's input conditioning: clamp to the range, then the rate limit."""
    u = min(max(u, lo), hi)
    if rate is not None and prev is not None:
        du = rate * ts
        u = min(max(u, prev - du), prev + du)
    return u


def fit(y, ref):
    """NRMSE fit in %: 100 (1 - ||y - ref|| / ||ref - mean(ref)||)."""
    m = sum(ref) / len(ref)
    num = math.sqrt(sum((a - b) ** 2 for a, b in zip(y, ref)))
    den = math.sqrt(sum((b - m) ** 2 for b in ref))
    return 100.0 * (1.0 - num / den) if den > 0 else float("nan")


def run_session(a, inputs_of):
    """The main session: hello, reset, steps, [reset + replay], close.  Returns a report."""
    plant = Plant(a.command, a.show_stderr)
    rep = {}
    try:
        t0 = time.perf_counter()
        hello = plant.read(a.start_timeout, "the hello")
        rep["hello_s"] = time.perf_counter() - t0
        ts, lo, hi, rate, safe, channels = check_hello(hello)
        rep.update(name=hello["name"], ts=ts, range=[lo, hi], channels=len(channels),
                   reproducible=bool(hello.get("reproducible", False)))
        print(f"hello: {hello['name']!r}, ts = {ts!r} s, input [{lo!r}, {hi!r}] "
              f"{hello['input'].get('unit') or ''}, safe {safe!r}, {len(channels)} channels, "
              f"reproducible {rep['reproducible']}; after {rep['hello_s']:.2f} s")
        if a.ts is not None and abs(ts - a.ts) > 1e-9 * a.ts:
            raise ProtocolFault(f"hello: ts = {ts!r}, the run needs {a.ts!r}")
        u_seq = inputs_of(lo, hi)
        u0 = a.rest if a.rest is not None else u_seq[0]

        def session(n_steps, what):
            t1 = time.perf_counter()
            plant.send({"type": "reset", "rest": a.rest})
            t, y, ch = check_sample(plant.read(START_TIMEOUT, f"the reset reply ({what})"),
                                    0, ts, len(channels))
            reset_s = time.perf_counter() - t1
            ts_list, ys, us, chs, walls = [t], [y], [], [ch], []
            prev = None
            for k in range(n_steps):
                u = limit(u_seq[k], prev, lo, hi, rate, ts)
                prev = u
                t1 = time.perf_counter()
                plant.send({"type": "step", "k": k, "u": u})
                t, y, ch = check_sample(plant.read(a.step_timeout, f"sample {k + 1} ({what})"),
                                        k + 1, ts, len(channels))
                walls.append(time.perf_counter() - t1)
                ts_list.append(t)
                ys.append(y)
                us.append(u)
                chs.append(ch)
            return dict(t=ts_list, y=ys, u=us, ch=chs, walls=walls, reset_s=reset_s)

        main = session(len(u_seq), "main run")
        rep["steps"] = len(u_seq)
        rep["reset_s"] = main["reset_s"]
        walls = sorted(main["walls"])
        if walls:
            rep["step_wall_mean_ms"] = 1000 * sum(walls) / len(walls)
            rep["step_wall_median_ms"] = 1000 * walls[len(walls) // 2]
            rep["step_wall_max_ms"] = 1000 * walls[-1]
            print(f"reset (rest = {a.rest!r}) in {main['reset_s']:.3f} s; {len(walls)} steps, "
                  f"wall per sample mean {rep['step_wall_mean_ms']:.2f} ms, median "
                  f"{rep['step_wall_median_ms']:.2f} ms, max {rep['step_wall_max_ms']:.2f} ms "
                  f"(ts = {1000 * ts:g} ms)")
        if rep["reproducible"] and a.replay > 0:
            n = min(a.replay, len(u_seq))
            again = session(n, "replay after a second reset")
            same = again["y"] == main["y"][: n + 1] and again["ch"] == main["ch"][: n + 1]
            rep["replay_identical"] = same
            print(f"second reset + {n} steps: {'identical' if same else 'DIFFERENT'} samples")
            if not same:
                raise ProtocolFault("the plant says reproducible, but a second reset did not "
                                    "replay the same samples")
        close_u = safe if safe is not None else u0
        plant.send({"type": "close", "u": close_u})
        plant.close_stdin()                       # as softpid does right after the close
        deadline = time.monotonic() + EXIT_WAIT
        replies = []                              # an optional bye, then end of file
        while True:
            line = plant.next_line(max(0.0, deadline - time.monotonic()))
            if line is None or line is TIMEOUT:
                break
            replies.append(parse_line(line, "the optional bye")["type"])
        if replies not in ([], ["bye"]):
            raise ProtocolFault(f"after close: {replies} messages, expected at most one bye")
        bye = bool(replies)
        status = plant.wait_exit(max(0.0, deadline - time.monotonic()))
        if status is None:
            raise ProtocolFault(f"the plant did not exit within {EXIT_WAIT:g} s of close")
        rep["close"] = f"{'bye, ' if bye else ''}exit status {status}"
        print(f"close (u = {close_u!r}): {rep['close']}")
        if status != 0:
            raise ProtocolFault(f"the plant exited with status {status} after close")
        rep["record"] = main
        return rep
    finally:
        plant.kill()
        if plant.stderr_tail and not a.show_stderr:
            rep["stderr_tail"] = list(plant.stderr_tail)[-3:]


def eof_check(a):
    """A plant must exit on end of file on stdin (softpid crashed or was killed)."""
    plant = Plant(a.command, False)
    try:
        check_hello(plant.read(a.start_timeout, "the hello (EOF check)"))
        plant.send({"type": "reset", "rest": a.rest})
        plant.read(START_TIMEOUT, "the reset reply (EOF check)")
        plant.close_stdin()
        status = plant.wait_exit(EXIT_WAIT)
        if status is None:
            raise ProtocolFault(f"the plant did not exit within {EXIT_WAIT:g} s of end of file "
                                "on its stdin")
        print(f"end of file on stdin after a reset: exit status {status}")
    finally:
        plant.kill()


def error_check(a):
    """A malformed line from softpid: the plant should answer with an error and fail."""
    plant = Plant(a.command, False)
    try:
        check_hello(plant.read(a.start_timeout, "the hello (error check)"))
        plant.proc.stdin.write("this is not JSON\n")
        plant.proc.stdin.flush()
        line = plant.next_line(5.0)
        if line is TIMEOUT or line is None:
            raise ProtocolFault("no reply within 5 s to a malformed line"
                                if line is TIMEOUT else "no reply to a malformed line: the "
                                "plant closed its stdout")
        msg = parse_line(line, "the reply to a malformed line")
        if msg["type"] != "error":
            raise ProtocolFault(f"reply to a malformed line: {line!r}, expected an error")
        status = plant.wait_exit(EXIT_WAIT)
        if status is None:
            raise ProtocolFault(f"the plant did not exit within {EXIT_WAIT:g} s of its error")
        if status == 0:
            raise ProtocolFault("the plant exited with status 0 after its error")
        print(f"malformed line: error {msg.get('message')!r}, exit status {status}")
    finally:
        plant.kill()


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if "--" not in argv:
        print(__doc__, file=sys.stderr)
        return 2
    cut = argv.index("--")
    ap = argparse.ArgumentParser(usage="check_protocol.py [options] -- COMMAND [ARGS...]")
    ap.add_argument("--rest", type=float, default=None,
                    help="rest input of the reset (default: null, the initial state)")
    ap.add_argument("--steps", type=int, default=None,
                    help="number of steps (default: all of --inputs, else 200)")
    ap.add_argument("--inputs", default=None, metavar="CSV",
                    help="take the inputs from the u column of this CSV")
    ap.add_argument("--held-before", action="store_true",
                    help="the CSV's row k holds the input held during (t_{k-1}, t_k]: step k "
                         "sends row k + 1")
    ap.add_argument("--compare", default=None, metavar="CSV",
                    help="fit of the plant's y against this CSV's t, y columns")
    ap.add_argument("--fit-from", type=float, default=2.5,
                    help="second fit over t >= this (default 2.5 s)")
    ap.add_argument("--target", type=float, default=None,
                    help="fail when a fit is below this (%%)")
    ap.add_argument("--ts", type=float, default=None, help="the sample time the run needs")
    ap.add_argument("--start-timeout", type=float, default=START_TIMEOUT)
    ap.add_argument("--step-timeout", type=float, default=5.0,
                    help="bound on each step reply, s (softpid's --plant-timeout, default 5)")
    ap.add_argument("--replay", type=int, default=50,
                    help="reproducible plants: steps replayed after a second reset (0: off)")
    ap.add_argument("--no-eof-check", dest="eof_check", action="store_false")
    ap.add_argument("--error-check", action="store_true",
                    help="also check that a malformed line gets an error reply and exit != 0")
    ap.add_argument("--out", default=None, help="write the samples t,u,y,<channels> here")
    ap.add_argument("--json", action="store_true", help="print a JSON summary line at the end")
    ap.add_argument("--show-stderr", action="store_true", help="echo the plant's stderr")
    a = ap.parse_args(argv[:cut])
    a.command = argv[cut + 1:]
    if not a.command:
        ap.error("no adapter command after --")

    def inputs_of(lo, hi):
        if a.inputs:
            u = read_csv_columns(a.inputs)["u"]
            u = u[1:] if a.held_before else u
            return u[: a.steps] if a.steps is not None else u
        return prbs_inputs(200 if a.steps is None else a.steps, lo, hi)

    ok = True
    summary = {"command": a.command}
    try:
        rep = run_session(a, inputs_of)
    except ProtocolFault as e:
        print(f"FAIL: {e}")
        return 1
    rec = rep.pop("record")
    summary.update(rep)
    if a.out:
        with open(a.out, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(["t", "u", "y"] + [f"ch{i + 1}" for i in range(rep["channels"])])
            for k, (t, y, ch) in enumerate(zip(rec["t"], rec["y"], rec["ch"])):
                u = rec["u"][k - 1] if k > 0 else ""   # held during (t_{k-1}, t_k]
                w.writerow([repr(t), repr(u) if u != "" else "", repr(y)]
                           + [repr(c) for c in ch])
        print(f"wrote {a.out} (row k: y(t_k) and the input held during (t_(k-1), t_k])")
    if a.compare:
        ref = read_csv_columns(a.compare)
        n = min(len(ref["y"]), len(rec["y"]))
        t_ref, y_ref, y = ref["t"][:n], ref["y"][:n], rec["y"][:n]
        worst_t = max(abs(x - r) for x, r in zip(rec["t"][:n], t_ref))
        tail = [i for i in range(n) if t_ref[i] >= a.fit_from - 1e-9]
        f_all = fit(y, y_ref)
        f_tail = fit([y[i] for i in tail], [y_ref[i] for i in tail])
        max_err = max(abs(p - r) for p, r in zip(y, y_ref))
        summary.update(fit_all=f_all, fit_tail=f_tail, max_abs_err_cm=max_err, compared=n)
        print(f"fit against {a.compare} ({n} samples, |t - t_ref| <= {worst_t:.1e} s): whole "
              f"record {f_all:.6f} %, t >= {a.fit_from:g} s {f_tail:.6f} %; max |y - y_ref| "
              f"{max_err:.3e} cm")
        if a.target is not None and min(f_all, f_tail) < a.target:
            print(f"FAIL: a fit is below the target {a.target:g} %")
            ok = False
    for check in ([eof_check] if a.eof_check else []) + ([error_check] if a.error_check else []):
        try:
            check(a)
        except ProtocolFault as e:
            print(f"FAIL: {e}")
            ok = False
    if a.json:
        print(json.dumps(summary))
    print("PASS" if ok else "FAIL")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
