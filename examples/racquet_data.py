"""Write examples/data/racquet: a phyphox export of three tosses, made by the simulator.

Not a real phone: the engine integrates the free body of config/racquet.yaml (principal
moments 1 : 9 : 10, written in a sensor frame turned 3 degrees off the principal
axes), thrown three times about its middle axis, 0.1-0.3 rad off, and 100 Hz
samples get gyroscope noise of 0.03 rad/s, as a phone would record them.  The three
flights are separated by pauses (START / PAUSE in meta/time.csv).  Run it with
``python examples/racquet_data.py`` to make the data again (seeded: the same files).
"""

import csv
import math
import os

import numpy as np
from scipy.spatial.transform import Rotation

from eps_ros import dynamics as eps

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "data", "racquet")
MOMENTS = np.array([1.0, 9.0, 10.0]) * 1e-3
#: The sensor's frame: 3 degrees about (1, 2, 2) / 3 from the principal axes.
SENSOR = Rotation.from_rotvec(math.radians(3.0) * np.array([1.0, 2.0, 2.0]) / 3.0).as_matrix()


def main():
    """Write the export (three tosses, seeded)."""
    rng = np.random.default_rng(2026)
    inertia = SENSOR @ np.diag(MOMENTS) @ SENSOR.T        # in the sensor's frame
    model = eps.model_of(eps.EPSSystem(eps.LieAlgebra.so(3), inertia, None, name="racquet"))
    rows, events, t0 = [], [("START", 0.0)], 0.0
    for k, (speed, off, flight) in enumerate([(12.0, 0.15, 1.1), (9.0, 0.25, 1.0),
                                              (14.0, 0.2, 0.9)]):
        x = np.array([math.sin(off) * math.cos(k), math.cos(off), math.sin(off) * math.sin(k)])
        w0 = SENSOR @ (x / np.sqrt(MOMENTS))
        w0 *= speed / np.linalg.norm(w0)
        path = eps.trajectory(model, flight, initial_omega=w0, dt=0.001, every=10)
        if k:
            events += [("PAUSE", t0), ("START", t0)]
        noisy = path.omega + rng.normal(scale=0.03, size=path.omega.shape)
        rows += [[t0 + t, *w] for t, w in zip(path.t, noisy)]
        t0 += float(path.t[-1]) + 0.01
    events.append(("PAUSE", t0))
    os.makedirs(os.path.join(OUT, "meta"), exist_ok=True)
    with open(os.path.join(OUT, "Raw Data.csv"), "w", newline="", encoding="utf-8") as out:
        out.write('"Time (s)","Gyroscope x (rad/s)","Gyroscope y (rad/s)",'
                  '"Gyroscope z (rad/s)","Absolute (rad/s)"\n')
        for t, *w in rows:
            out.write(",".join(f"{v:.9E}" for v in (t, *w, math.hypot(*w))) + "\n")
    with open(os.path.join(OUT, "meta", "time.csv"), "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out, quoting=csv.QUOTE_NONNUMERIC)
        writer.writerow(["event", "experiment time", "system time", "system time text"])
        for name, at in events:
            writer.writerow([name, at, 1766300000.0 + at, "made by examples/racquet_data.py"])


if __name__ == "__main__":
    main()
