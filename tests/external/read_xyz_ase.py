#!/usr/bin/env python3
"""Reads an extended XYZ file written by `tapas export xyz` with ASE and prints, per frame, what ASE
found: tap (from the comment line), cell lengths, positions and every per-grain array, as JSON.
  python3 read_xyz_ase.py FILE.xyz
"""
import json
import sys

import ase.io

frames = []
for atoms in ase.io.read(sys.argv[1], index=":", format="extxyz"):
    f = {"tap": int(atoms.info["tap"]), "cell": [float(v) for v in atoms.cell.lengths()],
         "positions": atoms.get_positions().tolist()}
    for name, values in atoms.arrays.items():
        if name not in ("numbers", "positions"):
            f[name] = values.tolist()
    frames.append(f)
json.dump(frames, sys.stdout)
