"""A random agent on skirmish: a random available function with random screen points.

    python examples/python/random_agent.py [--scenario 8m] [--episodes 5]
"""

import argparse

import numpy as np

import skirmish

parser = argparse.ArgumentParser()
parser.add_argument("--scenario", default="8m")
parser.add_argument("--episodes", type=int, default=5)
parser.add_argument("--seed", type=int, default=0)
args = parser.parse_args()

env = skirmish.SkirmishEnv(args.scenario, seed=args.seed)
rng = np.random.default_rng(args.seed)
outcomes = []
for episode in range(args.episodes):
    obs, info = env.reset()
    total, steps, done = 0.0, 0, False
    while not done:
        # Sample the function among the available ones, points uniformly.
        function = int(rng.choice(np.flatnonzero(info["action_mask"])))
        action = {"function": function, "screen": rng.integers(0, env.screen_size, 2),
                  "screen2": rng.integers(0, env.screen_size, 2)}
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        done = terminated or truncated
    outcomes.append(info["outcome"])
    print(f"episode {episode}: {info['outcome']:4} after {steps} steps, return {total:+.3f}"
          f"{' (time limit)' if truncated else ''}")
score = (outcomes.count("win") + outcomes.count("draw") / 2) / len(outcomes)
print(f"score {score:.3f} over {len(outcomes)} episodes")
print("the R baseline on the same scenario:", skirmish.evaluate("R", args.scenario, episodes=100, seed=args.seed))
