"""What physics step the elastic tendons allow, integrated as PyBullet lets them be (docs/env.md, "Why the step
stays at 2 ms").

    python docs/scripts/tendon_step_limits.py

The tendons are applied torques, tau = k (q* - q) - c qdot, computed before each step; PyBullet integrates them
semi-implicitly (v += dt M^-1 tau, then q += dt v). For one mode of inertia J the explicit spring and damper are
stable iff k dt^2 / J + 2 c dt / J < 4. The modes of a finger's tendon-coupled joints: each armature J_a is its
link's inertia about parallel flexion axes, so it loads the joints upstream of it too; a chain of n such joints
has the armature matrix J_a [[n, n-1, ..], ..., [1, .., 1]] (3 x 3 for ring and little, 2 x 2 for the distal
pairs), whose smallest eigenvalue is the lightest mode (the phalanges' own inertia, 1.2e-6 kg m^2 for a distal
one, only adds to it: these are bounds).

It prints, from the defaults of `workbench.sim.hand.TendonConfig`:
- the lightest modes and the largest stable step of the explicit spring and damper;
- what a backward-Euler (implicit) tendon torque computed outside the solver does: without the contact impulses
  of the same step (only the solver knows them) its torque at rest is the spring's divided by
  1 + dt (c + dt k) / J, a softer tendon; keeping the statics exact leaves the spring explicit with the damper
  divided by 1 + c dt / J, stable while k dt^2 / J + 2 c' dt / J < 4;
- the armature that a 4 or 5 ms step needs for half the stability bound (the probes of docs/configs/), the
  tendons' resonance it gives and what it adds to the proximal motors' load (their 1e-3 kg m^2 rotor);
- whether PyBullet gives the hand's mass matrix, which a per-mode scheme would need (`calculateMassMatrix` on the
  hand as a trial builds it).
"""

from __future__ import annotations

import math

import numpy as np

from workbench.sim.hand import MotorModelConfig, TendonConfig


def chain_inertia(n: int) -> np.ndarray:
    """The armature's part of the mass matrix of n tendon-coupled joints in series, in units of J_a."""
    return np.array([[n - max(i, j) for j in range(n)] for i in range(n)], dtype=float)


def largest_step(f, lo: float = 1e-5, hi: float = 0.05) -> float:
    """The largest dt with f(dt) < 0 (f increasing), by bisection."""
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < 0 else (lo, mid)
    return lo


def main() -> None:
    t = TendonConfig()
    k, c, ja = t.stiffness_n_m_per_rad, t.damping_n_m_s_per_rad, t.armature_kg_m2
    rotor = MotorModelConfig().armature_kg_m2
    print(f"tendon: k = {k} N m/rad, c = {c} N m s/rad, armature J_a = {ja:.3g} kg m^2; resonance of one joint "
          f"sqrt(k/J_a) = {math.sqrt(k / ja) / (2 * math.pi):.1f} Hz, damping ratio {c / (2 * math.sqrt(k * ja)):.2f}")
    for name, n in (("ring and little (3 joints)", 3), ("distal pairs (2 joints)", 2)):
        j = float(np.linalg.eigvalsh(chain_inertia(n)).min()) * ja
        explicit = largest_step(lambda dt: k * dt**2 / j + 2 * c * dt / j - 4)
        spring_only = math.sqrt(4 * j / k)
        exact_statics = largest_step(lambda dt: k * dt**2 / j + 2 * (c * dt / j) / (1 + c * dt / j) - 4)
        print(f"\n{name}: lightest mode J = {j:.3g} kg m^2 ({j / ja:.3f} J_a)")
        measured = " (measured: 2 ms stable, 2.1 ms diverges; the links' own inertia adds to J)" if n == 3 else ""
        print(f"  explicit spring and damper stable below {1e3 * explicit:.2f} ms{measured}")
        print(f"  an undamped explicit spring: below {1e3 * spring_only:.2f} ms")
        print(f"  exact statics, damper as backward Euler sees it (c' = c / (1 + c dt / J)): below "
              f"{1e3 * exact_statics:.2f} ms")
        for dt in (0.002, 0.02 / 6, 0.004, 0.005):
            soft = 1 + dt * (c + dt * k) / j
            print(f"  at {1e3 * dt:.3g} ms: a backward-Euler tendon without the contact impulses holds a static load "
                  f"with k / {soft:.1f}; the exact-statics damper is c x {1 / (1 + c * dt / j):.2f}")
    j3 = float(np.linalg.eigvalsh(chain_inertia(3)).min())
    print("\narmature for half the explicit bound (k dt^2 / J + 2 c dt / J = 2 on the lightest ring/little mode):")
    for dt in (0.004, 0.005):
        need = (k * dt**2 + 2 * c * dt) / (2 * j3)
        print(f"  {1e3 * dt:g} ms: J_a = {need:.3g} kg m^2 ({need / ja:.1f} x the default), resonance "
              f"{math.sqrt(k / need) / (2 * math.pi):.1f} Hz (the 20 ms control loop resolves up to 25 Hz), a distal "
              f"pair's two armatures {2 * need / rotor:.0%} of the proximal rotor's {rotor:g} kg m^2")
    print("\nthe hand's mass matrix from PyBullet (calculateMassMatrix, the default hand at its open pose):", flush=True)
    from workbench.core.bullet import pybullet as p
    from workbench.sim.env import HandEnv

    with HandEnv() as env:
        env.reset(object_key="golf_ball", seed=0, observe=False)
        hand = env.world.hand
        n = p.getNumJoints(hand.body, physicsClientId=hand.client)
        q = [s[0] for s in p.getJointStates(hand.body, list(range(n)), physicsClientId=hand.client)]
        try:
            m = p.calculateMassMatrix(hand.body, q, physicsClientId=hand.client)
            print(f"  given, {len(m)} x {len(m[0])}")
        except Exception as exc:  # pybullet.error, raised as a SystemError by this build
            print(f"  refused ({type(exc).__name__}); Bullet's inverse-dynamics tree rejects a link whose armature, "
                  f"written as inertia about the flexion axis, breaks I_xx + I_yy >= I_zz (its message above, on "
                  f"stderr: the first is a proximal link with the motor's 1e-3 kg m^2)")


if __name__ == "__main__":
    main()
