#!/usr/bin/env python3
"""Publish one target pose to pcc-ikd and print its answer: a client to copy.

Needs the pcc-replay package (`pip install ./tools`, or the clone's .venv),
which carries the generated LCM message classes:
    python3 examples/send_target.py [--lcm-url URL] [--enable]
--enable: if the daemon says DISABLED (daemon.require_enable), send ENABLE
first, as the operator would (the .deb's /etc config requires it).
"""
import argparse
import sys
import time

import lcm

from pcc_replay.kinematics import forward_kinematics, quaternion_from_matrix
from pcc_replay.lcmtypes import STATUS_NAMES, command_t, configuration_t, target_pose_t


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lcm-url", default="", help="LCM URL (default: LCM's default, as pcc-ikd uses)")
    ap.add_argument("--instance", type=int, default=0,
                    help="listen only to this pcc-ikd instance_id (its start-up line and status_t name it); "
                         "default: the first daemon heard")
    ap.add_argument("--enable", action="store_true", help="send ENABLE if the daemon is DISABLED")
    args = ap.parse_args()
    lc = lcm.LCM(args.lcm_url)

    # A reachable pose: the tip of a bent configuration (theta [rad], phi [rad], L [m]).
    R, p, _ = forward_kinematics([(0.3, 0.5, 0.12), (0.4, -1.0, 0.12), (0.2, 2.0, 0.09)])
    target = target_pose_t()
    target.seq = 1
    target.position = list(p)
    target.orientation = list(quaternion_from_matrix(R))  # (w, x, y, z), base to tip

    answers = []
    disabled = [False]
    pinned = [args.instance] if args.instance else []  # the daemon we listen to (LCM has no authentication)

    def on_answer(channel, data):
        m = configuration_t.decode(data)
        if not pinned:
            pinned.append(m.instance_id)  # the first daemon heard; a real client may take it from the config
        if m.instance_id != pinned[0]:
            print(f"send_target: ignoring a configuration_t from instance {m.instance_id}", file=sys.stderr)
            return
        disabled[0] = m.status == configuration_t.DISABLED
        if m.target_seq == target.seq and m.status not in (configuration_t.MOVING, configuration_t.SEARCHING):
            answers.append(m)  # the answer to our target (not an older one), once solved and the slew has arrived

    lc.subscribe("PCC_CONFIGURATION", on_answer)
    deadline = time.time() + 5.0  # a slew within daemon.motion's caps takes up to a few hundred ms
    enable_sent = False
    while not answers and time.time() < deadline:
        target.utime = int(time.time() * 1e6)  # [us since the epoch]
        if disabled[0] and args.enable and not enable_sent:
            cmd = command_t()
            cmd.utime, cmd.seq, cmd.command = target.utime, 1, command_t.ENABLE
            lc.publish("PCC_COMMAND", cmd.encode())
            enable_sent = True
            print("send_target: the daemon is DISABLED: sent ENABLE", file=sys.stderr)
        lc.publish("PCC_TARGET", target.encode())
        lc.handle_timeout(100)
    if not answers:
        hint = " (it is DISABLED: daemon.require_enable; --enable sends ENABLE)" if disabled[0] and not args.enable else ""
        print(f"send_target: no final answer from pcc-ikd within 5 s{hint}", file=sys.stderr)
        return 1
    a = answers[0]
    print(f"status {STATUS_NAMES.get(a.status, a.status)}, position error {a.position_error:.2e} m, "
          f"from pcc-ikd instance {a.instance_id}")
    for i in range(3):
        print(f"segment {i + 1}: theta {a.theta[i]:.6f} rad, phi {a.phi[i]:.6f} rad, length {a.length[i]:.6f} m")
    return 0 if a.status == configuration_t.OK else 1


if __name__ == "__main__":
    sys.exit(main())
