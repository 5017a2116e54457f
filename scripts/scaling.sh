#!/usr/bin/env bash
# Scaling of the solver with particle count (issue 5): wall time and peak memory at
# dx = 1, 0.5, 0.25 mm (7,845 / 31,417 / 125,629 particles) for
#   humidity  — a whole 28-day D1 run with effects = ["diffusion"];
#   cracking  — D1 with all effects over its first 72 minutes (the whole 28 days at 0.25 mm would
#               take hours here; the first steps hold the most failure rounds per step).
# Writes recordings/scaling/scaling.csv and prints it with the fitted exponents b of
# wall ≈ a·N^b. Usage: scripts/scaling.sh [dx ...]; WORKBENCH_BIN=path uses that binary instead
# of building one (`cargo build --release` without dev-dependencies rebuilds the dependencies in
# a target directory that `cargo test --release` keeps warm).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/workbench/target}"
bin="${WORKBENCH_BIN:-}"
if [[ -z "$bin" ]]; then
  cargo build --release --quiet
  bin="$CARGO_TARGET_DIR/release/workbench"
fi
out=recordings/scaling
mkdir -p "$out"
dxs=("${@:-1 0.5 0.25}")
# shellcheck disable=SC2206
dxs=(${dxs[@]})
csv="$out/scaling.csv"
echo "case,dx_mm,particles,wall_s,peak_rss_mb,equilibria,iterations" > "$csv"
measure() { # case dx args...
  local case=$1 dx=$2; shift 2
  local summary="$out/$case-$dx.json"
  /usr/bin/time -f "%e %M" -o "$out/time.txt" "$bin" --quiet --force --summary "$summary" "$@" \
    --set "geometry.dx_mm=$dx" > /dev/null
  read -r wall rss < "$out/time.txt"
  python3 - "$summary" "$case" "$dx" "$wall" "$rss" >> "$csv" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
c = s["counts"]
print(f'{sys.argv[2]},{sys.argv[3]},{s["particles"]["total"]},{sys.argv[4]},{int(sys.argv[5]) / 1024:.0f},{c["mechanics_solves"]},{c["mechanics_iterations"]}')
PY
}
for dx in "${dxs[@]}"; do
  measure humidity "$dx" --preset D1 --set 'effects=["diffusion"]'
  measure cracking "$dx" --preset D1 --set drying.t_end_days=0.05
done
python3 - "$csv" <<'PY'
import csv, math, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print(open(sys.argv[1]).read())
for case in ["humidity", "cracking"]:
    pts = [(math.log(int(r["particles"])), math.log(float(r["wall_s"]))) for r in rows if r["case"] == case]
    if len(pts) < 2:
        continue
    mx = sum(p[0] for p in pts) / len(pts); my = sum(p[1] for p in pts) / len(pts)
    b = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    print(f"{case}: wall ~ N^{b:.2f}")
PY
