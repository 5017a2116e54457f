#!/usr/bin/env bash
# Checks that two builds of the workbench give the same results bit for bit: runs D1, A4 and
# C4 at dx = 1 mm with each and compares their summaries (every recorded step's metrics, the
# counts, particles, aggregates, parameters and warnings; only the wall times may differ).
#
#   scripts/same_results.sh OLD_BINARY [NEW_BINARY]
#
# OLD_BINARY is a `workbench` built from an earlier commit, e.g.
#   git worktree add /tmp/old <commit> && (cd /tmp/old && cargo build --release)
# NEW_BINARY defaults to this checkout's release build.
set -euo pipefail
cd "$(dirname "$0")/.."
old="${1:?usage: scripts/same_results.sh OLD_BINARY [NEW_BINARY]}"
new="${2:-${CARGO_TARGET_DIR:-target}/release/workbench}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
status=0
for preset in D1 A4 C4; do
  for side in old new; do
    bin="$old"; [ "$side" = new ] && bin="$new"
    "$bin" --preset "$preset" --set geometry.dx_mm=1 --quiet --summary "$work/$preset-$side.json"
  done
  python3 - "$work/$preset-old.json" "$work/$preset-new.json" "$preset" <<'EOF' || status=1
import json, sys
old, new, name = json.load(open(sys.argv[1])), json.load(open(sys.argv[2])), sys.argv[3]
for doc in (old, new):
    doc.pop("timing")  # wall times differ from run to run
# Keys the new build adds (new metrics, new preset keys) are listed, not compared: the question
# is whether what both builds report is the same.
def common(a, b, where, added):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in set(b) - set(a):
            added.add(f"{where}.{k}".lstrip("."))
            b.pop(k)
        for k in set(a) & set(b):
            common(a[k], b[k], f"{where}.{k}", added)
    elif isinstance(a, list) and isinstance(b, list):
        for x, y in zip(a, b):
            common(x, y, f"{where}[]", added)
added = set()
common(old, new, "", added)
if added:
    print(f"{name}: keys only the new build writes (not compared): {', '.join(sorted(added))}")
diff = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
if diff:
    for k in diff:
        if isinstance(old.get(k), dict) and isinstance(new.get(k), dict):
            keys = sorted(set(old[k]) | set(new[k]))
            inner = [(j, old[k].get(j), new[k].get(j)) for j in keys if old[k].get(j) != new[k].get(j)]
            print(f"{name}: {k} differs: {inner[:5]}")
        elif isinstance(old.get(k), list) and isinstance(new.get(k), list):
            first = next((i for i, (a, b) in enumerate(zip(old[k], new[k])) if a != b), min(len(old[k]), len(new[k])))
            print(f"{name}: {k} differs from entry {first} on ({len(old[k])} against {len(new[k])} entries)")
        else:
            print(f"{name}: {k} differs: {old.get(k)!r} against {new.get(k)!r}")
    sys.exit(1)
steps = new["steps"]
print(f"{name}: identical ({len(steps)} recorded steps, {new['counts']['mechanics_iterations']} CG iterations, "
      f"final failed fraction {steps[-1].get('failed_fraction')})")
EOF
done
exit $status
