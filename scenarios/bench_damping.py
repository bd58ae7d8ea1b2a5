"""The paper's claim that the TPU's damping smooths mode switches, measured: Figs. 6 and 8 with
the default spring damping and without it.

Try: python scenarios/bench_damping.py --set scenario.compare_damping_nm_s_per_rad=0.1

Results (config.toml, metrics.json, log.npz, figures) go to
runs/bench-damping/ unless --out says otherwise.
Copy this file to build your own experiment: change the configuration below.
"""

import sys

from sea_arm.cli import main

if __name__ == "__main__":
    # Any key of the resolved config.toml can be given here, e.g. "--set", "seed=3".
    sys.exit(main(["run", "bench-damping", *sys.argv[1:]]))
