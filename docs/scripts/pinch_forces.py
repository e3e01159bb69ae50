"""Ground truth of a pinch, per control tick: how the touch line sits in the friction cones, and what each finger
pushes with in the wrap (docs/holding.md, "The gelatin box").

    python docs/scripts/pinch_forces.py --object gelatin_box --condition benchmark --seed 0 --trials 0-19

For each trial (the collection's own trial seeds, `dataset.trial_seed`) it prints the outcome and, per phase, the
range of the angle between the thumb-middle touch line and each pinch fingertip's contact normal (from the
solver's contact points, force-weighted): the pinch holds without any load only while both stay inside the
friction cone, atan(mu). With `--wrap` it also prints, every other tick of the wrap, each finger's solver normal
force on the object / the size of its friction force (N), and how far the object has moved since the squeeze
began. Everything here is ground truth, read only for this diagnosis; the robot never acts on it.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from workbench.data.dataset import trial_seed
from workbench.sim.env import HandEnv
from workbench.objects.catalog import open_catalog
from workbench.protocol.trial import ScriptedProtocol, TrialFailed


def trial_range(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def pinch_angles(world) -> tuple[float, float] | None:
    """(thumb, middle) angle (deg) between the touch line and the contact normal, or None without both touches."""
    contacts = world.hand_object_contacts()
    points = {}
    for finger in ("thumb", "middle"):
        cps = [cp for cp in contacts.get(world.fingertips[finger].link, ()) if cp[9] > 0]
        if not cps:
            return None
        force = sum(cp[9] for cp in cps)
        position = sum(np.array(cp[5]) * cp[9] for cp in cps) / force  # on the fingertip
        normal = sum(np.array(cp[7]) * cp[9] for cp in cps)  # from the object toward the fingertip
        points[finger] = (position, normal / np.linalg.norm(normal))
    line = points["middle"][0] - points["thumb"][0]
    line /= np.linalg.norm(line)
    thumb = math.degrees(math.acos(np.clip(-points["thumb"][1] @ line, -1, 1)))
    middle = math.degrees(math.acos(np.clip(points["middle"][1] @ line, -1, 1)))
    return thumb, middle


def finger_forces(world) -> dict[str, tuple[float, float]]:
    """Finger -> (normal force, friction force) on the object (N), summed over the finger's links."""
    contacts = world.hand_object_contacts()
    out = {}
    for finger, links in world.hand.finger_links.items():
        normal = sum(cp[9] for link in links for cp in contacts.get(link, ()))
        friction = sum(math.hypot(cp[10], cp[12]) for link in links for cp in contacts.get(link, ()))
        out[finger] = (normal, friction)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--object", default="gelatin_box")
    parser.add_argument("--condition", default="benchmark", choices=("stabilized", "benchmark"))
    parser.add_argument("--seed", type=int, default=0, help="collection seed")
    parser.add_argument("--trials", default="0-19", help="trial indices, e.g. 0-19 or 3,10,17")
    parser.add_argument("--wrap", action="store_true", help="also print the fingers' forces through the wrap")
    args = parser.parse_args()
    friction = open_catalog(None)[args.object].friction
    print(f"{args.object}, {args.condition}, seed {args.seed}: friction {friction:g}, cone "
          f"{math.degrees(math.atan(friction)):.1f} deg")
    env = HandEnv()
    for trial in trial_range(args.trials):
        angles: dict[str, list[tuple[float, float]]] = {}
        wrap_rows: list[tuple] = []

        def on_tick(protocol, row):
            world = protocol.env.world
            a = pinch_angles(world)
            if a is not None:
                angles.setdefault(protocol.phase, []).append(a)
            if args.wrap and protocol.phase in ("squeeze", "wrap"):
                wrap_rows.append((world.time_s, protocol.phase, finger_forces(world), world.object_pose()[0]))

        protocol = ScriptedProtocol(env, args.condition, on_tick=on_tick)
        try:
            protocol.run(args.object, trial_seed(args.seed, args.object, trial))
            status = "ok"
        except TrialFailed as exc:
            status = exc.status
        phases = " | ".join(
            f"{phase} thumb {np.min(np.array(v)[:, 0]):4.1f}-{np.max(np.array(v)[:, 0]):4.1f} "
            f"middle {np.min(np.array(v)[:, 1]):4.1f}-{np.max(np.array(v)[:, 1]):4.1f}"
            for phase, v in angles.items())
        presentation = "antipodal" if protocol.extras.get("presentation_antipodal") else "not antipodal"
        print(f"trial {trial:2d} {status:8s} ({presentation}) {phases}", flush=True)
        if args.wrap and wrap_rows:
            start = next(r[3] for r in wrap_rows)
            last_squeeze = [r for r in wrap_rows if r[1] == "squeeze"][-1:]
            for t, phase, forces, position in last_squeeze + [r for r in wrap_rows if r[1] == "wrap"][::2]:
                pushes = " ".join(f"{f} {n:4.1f}/{fr:4.1f}" for f, (n, fr) in forces.items())
                moved = 1e3 * np.linalg.norm(position - start)
                print(f"    {t:5.2f} s {phase:7s} {pushes}  moved {moved:4.1f} mm")


if __name__ == "__main__":
    main()
