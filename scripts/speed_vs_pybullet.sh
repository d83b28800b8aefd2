#!/usr/bin/env bash
# Side-by-side speed of the finger simulation: PyBullet/SoMo (the peers' script, 0.1 ms) and
# softpid's criterion bench (default settings), in one run on this machine.
# Needs a Python venv with pybullet==3.2.7 and numpy: PYTHON=/path/to/venv/bin/python.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
PEERS=../shared/reference/peers
out=$(mktemp)
for n in 5 10 20 40; do
  for api in loop array; do
    (cd "$PEERS" && "$PY" run_pybullet_finger.py --experiment speed --segments "$n" --dt 1e-4 \
        --duration 2 --repeats 3 --api "$api" 2>/dev/null | tail -n 1) >> "$out"
  done
done
cargo bench --bench plant -- --warm-up-time 1 --measurement-time 3 finger_1s_default 2>/dev/null \
  | grep -E '^finger_1s_default/[0-9]+ +time:' > "$out.rs"
python3 - "$out" "$out.rs" <<'PY'
import json, re, sys
py = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
rs = {}
for l in open(sys.argv[2]):
    m = re.match(r"finger_1s_default/(\d+)\s+time:\s+\[\S+ \S+ (\S+) (\S+)", l)
    if m:
        v, unit = float(m.group(2)), m.group(3)
        rs[int(m.group(1))] = v * {"ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}[unit]
print("| N | SoMo-style loop (wall s / sim s) | PyBullet batched | softpid | × SoMo | × batched |")
print("|---|---|---|---|---|---|")
for n in sorted(rs):
    loop = next(r["median_wall_per_sim_s"] for r in py if r["segments"] == n and r["api"] == "loop")
    arr = next(r["median_wall_per_sim_s"] for r in py if r["segments"] == n and r["api"] == "array")
    print(f"| {n} | {loop:.3f} | {arr:.3f} | {rs[n]*1e3:.3f} ms | {loop/rs[n]:.0f} | {arr/rs[n]:.0f} |")
PY
