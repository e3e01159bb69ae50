"""Ground truth of each contact on the object, per control tick: where each pinch fingertip touches it (in the
object's own frame), how deep and how hard, and which other hand links push it (docs/holding.md, "The squeeze's
depth").

    python docs/scripts/contact_trace.py --object sponge --condition benchmark --seed 0 --trials 2,17 --every 3

For each trial (the collection's own trial seeds, `dataset.trial_seed`) it prints the operator's presentation
(the object's pose at the first tick: position, m; orientation, xyzw) and the outcome, then every `--every`-th tick: the phase, whether the operator
still holds the object, how far the object has moved since the first tick (mm, world), and per pinch fingertip
the solver's normal force (N), the deepest penetration (mm), the force-weighted contact point and normal in the
object's frame (mm; the sponge's frame has z across its 14 mm thickness) and the number of contact points; then
each other link that pushes the object, with its force (N) and the height of its first contact point in the
object's frame (mm). Everything here is ground truth, read only for this diagnosis; the robot never acts on it.
"""

from __future__ import annotations

import argparse

import numpy as np
import pybullet as p

from workbench.data.dataset import trial_seed
from workbench.sim.env import PINCH_FINGERS, HandEnv
from workbench.protocol.trial import ScriptedProtocol, TrialFailed

from pinch_forces import trial_range  # docs/scripts, this script's folder


def contact_line(world) -> str:
    """One tick's contacts, as described in the module's docstring."""
    pos, orn = world.object_pose()
    _, inverse = p.invertTransform(pos.tolist(), orn.tolist())
    to_object = np.array(p.getMatrixFromQuaternion(inverse)).reshape(3, 3)
    contacts = world.hand_object_contacts()
    tips = {world.fingertips[f].link for f in PINCH_FINGERS}
    parts = []
    for finger in PINCH_FINGERS:
        cps = [cp for cp in contacts.get(world.fingertips[finger].link, ()) if cp[9] > 0]
        if not cps:
            parts.append(f"{finger}: -")
            continue
        force = sum(cp[9] for cp in cps)
        at = to_object @ (sum(np.array(cp[6]) * cp[9] for cp in cps) / force - pos)
        normal = sum(np.array(cp[7]) * cp[9] for cp in cps)
        normal = to_object @ (normal / np.linalg.norm(normal))
        depth = max(-cp[8] for cp in cps)
        parts.append(f"{finger}: {force:4.1f} N {1e3 * depth:4.1f} mm at ({', '.join(f'{1e3 * v:5.1f}' for v in at)})"
                     f" n ({', '.join(f'{v:4.1f}' for v in normal)}) x{len(cps)}")
    names = {index: name for name, index in world.hand.link_index.items()}
    others = []
    for link, cps in contacts.items():
        force = sum(cp[9] for cp in cps)
        if link not in tips and force > 0:
            height = (to_object @ (np.array(cps[0][6]) - pos))[2]
            others.append(f"{names.get(link, link)} {force:.1f} N at z {1e3 * height:.1f}")
    return " | ".join(parts) + ("  others: " + ", ".join(others) if others else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--object", default="sponge")
    parser.add_argument("--condition", default="benchmark", choices=("stabilized", "benchmark"))
    parser.add_argument("--seed", type=int, default=0, help="collection seed")
    parser.add_argument("--trials", default="0", help="trial indices, e.g. 0-19 or 2,10,17")
    parser.add_argument("--every", type=int, default=3, help="print every n-th control tick")
    args = parser.parse_args()
    if args.every < 1:
        parser.error(f"--every {args.every}: expected a whole number of ticks >= 1")
    env = HandEnv()
    for trial in trial_range(args.trials):
        rows: list[tuple] = []

        def on_tick(protocol, row):
            world = protocol.env.world
            position, orientation = world.object_pose()
            rows.append((world.time_s, protocol.phase, protocol.env.holding, position, orientation,
                         contact_line(world)))

        protocol = ScriptedProtocol(env, args.condition, on_tick=on_tick)
        try:
            protocol.run(args.object, trial_seed(args.seed, args.object, trial))
            status = "ok"
        except TrialFailed as exc:
            status = f"{exc.status}: {exc}"
        start, orientation = rows[0][3], rows[0][4]  # the first tick: where the operator presents it
        print(f"trial {trial}: presented at {np.round(start, 5).tolist()} {np.round(orientation, 4).tolist()}, "
              f"moved {1e3 * protocol.extras['presentation_move_m']:.0f} mm from the drawn pose; {status}")
        for t, phase, holding, position, _, line in rows[::args.every]:
            moved = 1e3 * np.linalg.norm(position - start)
            print(f"  {t:5.2f} s {phase:9s} {'held ' if holding else 'free '} moved {moved:4.1f} mm  {line}")


if __name__ == "__main__":
    main()
