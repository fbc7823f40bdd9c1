#!/usr/bin/env python3
"""The synthetic inputs of measure.sh, as TRC: gauss (10 markers at rest, Gaussian noise of sigma
10 mm), uniform (+-20 mm), alternate (smooth motion, each marker seen every other frame), one
(a single frame). 100 Hz, 30 s. Usage: make_inputs.py KIND OUT.trc"""
import random, sys, math
def write(path, rate, frames, markers, value):
    with open(path, "w") as f:
        f.write(f"PathFileType\t4\t(X/Y/Z)\t{path}\n")
        f.write("DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n")
        f.write(f"{rate}\t{rate}\t{frames}\t{markers}\tmm\t{rate}\t1\t{frames}\n")
        f.write("Frame#\tTime\t" + "\t\t\t".join(f"M{k+1}" for k in range(markers)) + "\t\t\n")
        f.write("\t\t" + "\t".join(f"X{k+1}\tY{k+1}\tZ{k+1}" for k in range(markers)) + "\n\n")
        for i in range(frames):
            cells = []
            for k in range(markers):
                v = value(i, k)
                cells += ["", "", ""] if v is None else [f"{c:.5f}" for c in v]
            f.write(f"{i+1}\t{i/rate:.5f}\t" + "\t".join(cells) + "\n")
rnd = random.Random(1)
centre = [(rnd.uniform(-500, 500), rnd.uniform(-500, 500), rnd.uniform(0, 1500)) for _ in range(10)]
kind = sys.argv[1]; out = sys.argv[2]
if kind == "gauss":   # sigma 10 mm around fixed points
    write(out, 100, 3000, 10, lambda i, k: tuple(c + rnd.gauss(0, 10) for c in centre[k]))
elif kind == "uniform":  # +-20 mm uniform
    write(out, 100, 3000, 10, lambda i, k: tuple(c + rnd.uniform(-20, 20) for c in centre[k]))
elif kind == "alternate":  # smooth motion, each marker seen every other frame
    def v(i, k):
        if (i + k) % 2: return None
        t = i / 100
        return (centre[k][0] + 300*math.sin(1.3*t + k), centre[k][1] + 200*math.cos(0.9*t + k), centre[k][2] + 100*math.sin(2.1*t))
    write(out, 100, 3000, 10, v)
elif kind == "one":
    write(out, 100, 1, 10, lambda i, k: centre[k])
