"""Paper Fig. 8: the sine with a push above the threshold near its top; the modified reference
yields and stays under the 210 deg limit, then converges back.

Try: python scenarios/bench_sine_disturbed.py --set 'scenario.push_force_n=[5.0]'

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-sine-disturbed/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-sine-disturbed", *sys.argv[1:]]))
