"""`handshake-tug`: the handshake with a 5.8 N pull during the grip.

Try: python scenarios/handshake_tug.py --set controller.mode=rigid   (the same person, a rigid arm)

Results (config.toml, metrics.json, log.npz, figures) go to
runs/handshake-tug/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "handshake-tug", *sys.argv[1:]]))
