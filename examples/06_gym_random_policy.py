"""A random policy in the gymnasium adapter: uniform actions on the 9 motors for a few episodes, and what they
earn (the pinch reward: ticks with both thumb and middle pressing after the operator let go).

Shows `gym.make`, seeded resets over several objects, `action_space.sample()` seeded through `action_space.seed`,
and `terminated` / `truncated`. A starting point for learning an exploratory behaviour.
Run: python examples/06_gym_random_policy.py [EPISODES] [TICKS]
"""

import sys

import gymnasium as gym

import workbench.sim.gym  # noqa: F401 - registers the environment


def main(argv: list[str]) -> int:
    episodes = int(argv[0]) if argv else 3
    ticks = int(argv[1]) if len(argv) > 1 else 100
    env = gym.make(workbench.sim.gym.ENV_ID, max_ticks=ticks)
    env.action_space.seed(0)
    objects = ("tennis_ball", "sponge", "tomato_soup_can")
    for episode in range(episodes):
        key = objects[episode % len(objects)]
        obs, info = env.reset(seed=episode, options={"object": key})
        total, n = 0.0, 0
        while True:
            obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
            total, n = total + reward, n + 1
            if terminated or truncated:
                break
        how = "dropped" if terminated else "out of time"
        print(f"episode {episode} ({key}): {n} ticks, reward {total:.0f}, ended {how}")
    env.close()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
