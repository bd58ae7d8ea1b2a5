"""The arm holds 20 seeded random poses with nobody touching it; the interaction-torque
estimate must stay within one spring-encoder count of zero while the springs carry the arm.

Try: python scenarios/arm_hold.py --set estimator.gravity=false   (the estimate then reads gravity)
     python scenarios/arm_hold.py --set 'probe.hand_force_n=[0, 0, -2]'   (compare with J^T F)

Results (config.toml, metrics.json, log.npz, figures) go to
runs/arm-hold/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "arm-hold", *sys.argv[1:]]))
