"""Paper section 3.1: 50 g masses at 0.05 m are added to the MX-28 until it yields;
T_max and, by eq. 1, the target spring stiffness Kd.

Try: python scenarios/bench_load_test.py --set servos.rig.supply_v=14.8

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-load-test/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-load-test", *sys.argv[1:]]))
