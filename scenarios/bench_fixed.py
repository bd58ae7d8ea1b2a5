"""Paper Fig. 6: a fixed reference and pushes at the tip, two below and two above the threshold.

Try: python scenarios/bench_fixed.py --set springs.bench.tau0_nm=0.3 --set controller.mode=rigid

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-fixed/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-fixed", *sys.argv[1:]]))
