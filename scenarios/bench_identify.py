"""The identification recording: load sweep, fine load test, unloading, plucks, goal steps.

Try: python scenarios/bench_identify.py --set plant.ks_scale=1.1 --set sensors.noise_std_deg=0.05
then: sea-arm identify runs/bench-identify

Results (config.toml, metrics.json, log.npz, the recording's figure) go to
runs/bench-identify/ unless --out says otherwise; `sea-arm identify` reads that folder.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "scenario.plucks=10".
    sys.exit(main(["run", "bench-identify", *sys.argv[1:]]))
