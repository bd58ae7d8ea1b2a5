"""`handshake-nominal`: the handshake gesture with nobody touching (false switches).

Try: python scenarios/handshake_nominal.py --set springs.shoulder_pitch.tau0_nm=0.5
     (a lower shoulder threshold: does the untouched gesture still stay out of compensation?)

Results (config.toml, metrics.json, log.npz, figures) go to
runs/handshake-nominal/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "handshake-nominal", *sys.argv[1:]]))
