#!/usr/bin/env bash
# Measures `tapas import lammps` on synthetic dumps: CONFIGS configuration files of GRAINS grains
# (id x y z vx vy vz omegax omegay omegaz, 17 significant digits, as the test inputs write them) and,
# with CONTACTS=1, one pair/local file per configuration with 1.5 contacts per grain.
#   benches/import_dumps.sh [CONFIGS=1000] [GRAINS=2000] [CONTACTS=0]   (tapas from target/, or $TAPAS)
set -euo pipefail
configs=${1:-1000}; grains=${2:-2000}; contacts=${3:-0}
tapas=${TAPAS:-$(dirname "$0")/../target/debug/tapas}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work" "$configs" "$grains" "$contacts" <<'PY'
import os, random, sys
work, n_cfg, n, with_contacts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4] == "1"
width = 53.3
per_row = int(width) - 1
rng = random.Random(1)
for k in range(n_cfg):
    rows, pos = [], []
    for a in range(n):
        i, j = a % per_row, a // per_row
        x, y, z = 0.6 + i * (width - 1.2) / (per_row - 1) + rng.uniform(-0.05, 0.05), 0.55 + rng.uniform(-0.05, 0.05), 0.5 + 0.99 * j
        pos.append((x, y, z))
        v = [rng.gauss(0, 1e-4) for _ in range(6)]
        rows.append("%d %.17g %.17g %.17g %s" % (a + 1, x, y, z, " ".join("%.17g" % c for c in v)))
    gamma = 16 - 2 * (k * 6 // n_cfg)
    head = "ITEM: TIMESTEP\n%d\nITEM: NUMBER OF ATOMS\n%d\nITEM: BOX BOUNDS ff ff mm\n0 %g\n0 1.1\n0 %g\n" % (k * 100000, n, width, 0.99 * n / per_row + 2)
    with open(os.path.join(work, "cfg.G%d.k%d.txt" % (gamma, k)), "w") as f:
        f.write(head + "ITEM: ATOMS id x y z vx vy vz omegax omegay omegaz\n" + "\n".join(rows) + "\n")
    if with_contacts:
        pairs = []
        for a in range(n):
            for b in (a + 1, a + per_row):
                if b < n and len(pairs) < 1.5 * n:
                    d = sum((p - q) ** 2 for p, q in zip(pos[a], pos[b])) ** 0.5
                    pairs.append("%d %d %.17g 1.5 0 0.25 0 0 0" % (a + 1, b + 1, d))
        head = head.replace("NUMBER OF ATOMS\n%d" % n, "NUMBER OF ENTRIES\n%d" % len(pairs))
        with open(os.path.join(work, "pairs.k%d.txt" % k), "w") as f:
            f.write(head + "ITEM: ENTRIES c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3] c_pf[4] c_pf[5] c_pf[6] c_pf[7]\n" + "\n".join(pairs) + "\n")
PY
echo "inputs: $(du -sh "$work" | cut -f1) in $configs configuration files of $grains grains (contacts: $contacts)"
extra=()
if [ "$contacts" = 1 ]; then extra=(--contacts "$work"/pairs.k*.txt); fi
/usr/bin/env time -f "import: %e s wall, %U s user, %S s system, %M kB peak RSS" \
  "$tapas" import lammps --pattern 'cfg.G{gamma}.k{tap}.txt' "$work" --width 53.3 --out "$work/run" "${extra[@]}"
echo "output: $(du -sh "$work/run" | cut -f1)"
