"""`wave-hold`: a person grabs the waving forearm for 1 s, then lets go.

Try: python scenarios/wave_hold.py --set controller.mode=rigid   (the same person, a rigid arm)

Results (config.toml, metrics.json, log.npz, figures) go to
runs/wave-hold/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "wave-hold", *sys.argv[1:]]))
