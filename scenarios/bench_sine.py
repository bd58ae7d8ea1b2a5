"""Paper Fig. 7: a sine reference at the servo's top speed, nobody touching: no switch.

Try: python scenarios/bench_sine.py --set scenario.speed_fraction=1.0

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-sine/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-sine", *sys.argv[1:]]))
