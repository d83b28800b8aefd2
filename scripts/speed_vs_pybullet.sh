#!/usr/bin/env bash
# Side-by-side speed of the finger simulation: PyBullet/SoMo (the peers' script, 0.1 ms) and
# softpid's criterion bench (default settings), in one run on this machine.
# Needs a Python venv with pybullet==3.2.7 and numpy: PYTHON=/path/to/venv/bin/python.
# The peers' scripts are not part of this repository (see tests/data/reference/README.md):
# give their folder as the first argument or in SOFTPID_PEERS.
#   scripts/speed_vs_pybullet.sh /path/to/peers
set -euo pipefail
PEERS=${1:-${SOFTPID_PEERS:-}}
if [ -z "$PEERS" ] || [ ! -f "$PEERS/run_pybullet_finger.py" ]; then
  echo "speed_vs_pybullet.sh: the peers' folder (with run_pybullet_finger.py) is needed:" \
       "pass it as the first argument or set SOFTPID_PEERS (got '${PEERS}')" >&2
  exit 2
fi
PEERS=$(cd "$PEERS" && pwd)
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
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
