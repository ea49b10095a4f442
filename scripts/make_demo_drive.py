#!/usr/bin/env python3
"""Builds data/demo/drive.csv: three bundled BorealTC runs (ASPHALT/04,
SNOW/16, FLOORING/02) joined end to end on one continuous 100 Hz clock, with a
`terrain` label column, so that the README's main command shows terrain
changes. The joins are artificial (see data/borealtc-mini/README.md)."""
import csv
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MINI = os.path.join(ROOT, "data", "borealtc-mini")
OUT = os.path.join(ROOT, "data", "demo", "drive.csv")
RUNS = [("ASPHALT", "04"), ("SNOW", "16"), ("FLOORING", "02")]

os.makedirs(os.path.dirname(OUT), exist_ok=True)
with open(OUT, "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["time", "wx", "wy", "wz", "ax", "ay", "az", "terrain"])
    i = 0
    for terrain, run in RUNS:
        with open(os.path.join(MINI, terrain, f"imu_{run}.csv"), newline="") as g:
            for row in csv.DictReader(g):
                w.writerow([f"{i / 100:.2f}", row["wx"], row["wy"], row["wz"], row["ax"], row["ay"], row["az"], terrain])
                i += 1
print(f"wrote {i} samples to {OUT}")
