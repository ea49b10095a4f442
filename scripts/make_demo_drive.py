#!/usr/bin/env python3
"""Builds data/demo/drive.csv: three bundled BorealTC runs (ASPHALT/04,
SNOW/16, FLOORING/02) joined end to end on one continuous 100 Hz clock, with a
`terrain` label column, so that the README's main command shows terrain
changes. The joins are artificial (see data/borealtc-mini/README.md).

Beside it, data/demo/drive.wheel.csv holds the same runs' wheel-service
readings (`pro_XX.csv`: time, curL, curR, velL, velR, ≈ 6.5 Hz) on the same
clock: each run's IMU and wheel files share their time origin, so a reading
at run time t goes to the drive time of the run's first IMU sample plus t.
Readings after a run's last IMU sample are dropped (they would overlap the
next run's)."""
import csv
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MINI = os.path.join(ROOT, "data", "borealtc-mini")
OUT = os.path.join(ROOT, "data", "demo", "drive.csv")
WHEEL_OUT = os.path.join(ROOT, "data", "demo", "drive.wheel.csv")
RUNS = [("ASPHALT", "04"), ("SNOW", "16"), ("FLOORING", "02")]
RATE_HZ = 100

os.makedirs(os.path.dirname(OUT), exist_ok=True)
with open(OUT, "w", newline="") as f, open(WHEEL_OUT, "w", newline="") as fw:
    w = csv.writer(f)
    ww = csv.writer(fw)
    w.writerow(["time", "wx", "wy", "wz", "ax", "ay", "az", "terrain"])
    ww.writerow(["time", "curL", "curR", "velL", "velR"])
    i = 0
    n_wheel = 0
    for terrain, run in RUNS:
        start = i
        with open(os.path.join(MINI, terrain, f"imu_{run}.csv"), newline="") as g:
            for row in csv.DictReader(g):
                w.writerow([f"{i / RATE_HZ:.2f}", row["wx"], row["wy"], row["wz"], row["ax"], row["ay"], row["az"], terrain])
                i += 1
        run_end_s = (i - 1 - start) / RATE_HZ
        with open(os.path.join(MINI, terrain, f"pro_{run}.csv"), newline="") as g:
            for row in csv.DictReader(g):
                t = float(row["time"])
                if t > run_end_s:
                    break
                ww.writerow([f"{start / RATE_HZ + t:.4f}", row["curL"], row["curR"], row["velL"], row["velR"]])
                n_wheel += 1
print(f"wrote {i} samples to {OUT} and {n_wheel} wheel readings to {WHEEL_OUT}")
