"""Paper section 4.1 / Fig. 5: 50 g steps on the 0.05 m flywheel across the 10 deg range, read
through the 0.3 deg encoder; least-squares stiffness and R^2.

Try: python scenarios/bench_stiffness.py --set sensors.encoder_resolution_deg=1.0

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-stiffness/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-stiffness", *sys.argv[1:]]))
