"""`wave-bump`: a person's forearm (2 kg, 0.5 m/s) knocks into the waving forearm.

Try: python scenarios/wave_bump.py --set controller.mode=rigid   (the same person, a rigid arm)

Results (config.toml, metrics.json, log.npz, figures) go to
runs/wave-bump/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "wave-bump", *sys.argv[1:]]))
