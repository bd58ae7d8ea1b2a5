"""The elbow closes on a person's forearm caught in its fold, 8 cm from its axis, and holds it
3 s: the quasi-static clamping force against ISO/TS 15066 (the forearm's 160 N), beside its closed
forms (the servo's cap over the lever; the hybrid controller's threshold over the lever).

Try: python scenarios/elbow_fold.py --set controller.mode=rigid   (no yield: the cap presses)
     python scenarios/elbow_fold.py --set scenario.region=hand --set scenario.lever_m=0.02

Results (config.toml, metrics.json, log.npz, clamp.png) go to
runs/elbow-fold/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "elbow-fold", *sys.argv[1:]]))
