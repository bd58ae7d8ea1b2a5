"""A person shakes the robot's hand: the arm reaches (0.92 s), the person grips, shakes at 4 Hz
by 2 cm and lets go (1.96 s), the arm returns (0.75 s). Prints the safety verdict.

    python scenarios/handshake.py                       # the default person
    python scenarios/handshake.py --stiff --tug 5       # a stiff grip that pulls with 5 N
    python scenarios/handshake.py --controller rigid    # the same person with a rigid arm

Results go to runs/handshake-script/ (config.toml, metrics.json, log.npz, safety.png).
"""

import argparse

from sea_arm.runner import build_config, run_scenario
from sea_arm.safety.criteria import verdict

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument(
    "--controller", default="sea-hybrid", choices=["sea-hybrid", "sea-pid", "rigid"]
)
parser.add_argument("--stiff", action="store_true", help="a 1000 N/m grip instead of 400 N/m")
parser.add_argument("--tug", type=float, default=0.0, help="pull towards the person [N]")
parser.add_argument("--out", default="runs/handshake-script")
args = parser.parse_args()

sets = [f"controller.mode={args.controller}", f"scenario.tug_force_n=[{args.tug}, 0, 0]"]
if args.stiff:
    sets.append("scenario.grip_stiffness_n_per_m=1000")
config = build_config("handshake", sets=sets)
metrics = run_scenario("handshake", config, args.out)

print(
    f"controller {args.controller}: peak contact force {metrics['peak_contact_force_n']:.1f} N "
    f"(ISO/TS 15066 hand limit {metrics['iso15066']['quasi_static_limit_n']:.0f} N)"
)
for joint, torque in metrics["peak_servo_torque_nm"].items():
    limit = metrics["servo_max_torque_nm"][joint]
    print(f"  {joint:15s} peak servo torque {torque:.2f} of {limit:.2f} N m")
failures = verdict(metrics)
print("safe" if not failures else "NOT safe: " + "; ".join(failures))
print(f"results in {args.out}/")
