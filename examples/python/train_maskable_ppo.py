"""Stable-Baselines3-contrib's MaskablePPO on skirmish (a short run; it need not win).

    pip install torch stable-baselines3 sb3-contrib
    python examples/python/train_maskable_ppo.py [--scenario 4m] [--steps 20000] [--screen 48]

The Dict action becomes MultiDiscrete([5, S, S, S, S]) (skirmish.wrappers.FlatActions) and
MaskablePPO masks the functions that are not available. The observation keeps its Dict
form (SB3's MultiInputPolicy: a CNN over feature_screen, an MLP over the rest). It ends
by evaluating the trained policy (deterministic) beside the scripted baselines, 100
episodes each, with skirmish.evaluate's seeds.
"""

import argparse
import time

import numpy as np
import torch
from sb3_contrib import MaskablePPO
from sb3_contrib.common.wrappers import ActionMasker
from stable_baselines3.common.vec_env import DummyVecEnv

import skirmish
from skirmish.wrappers import FlatActions

parser = argparse.ArgumentParser()
parser.add_argument("--scenario", default="4m")
parser.add_argument("--steps", type=int, default=20_000)
parser.add_argument("--screen", type=int, default=48,
                    help="screen size (the scenario's is 84; SB3's CNN needs 36 or more)")
parser.add_argument("--envs", type=int, default=4)
parser.add_argument("--seed", type=int, default=0)
parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
args = parser.parse_args()
torch.set_num_threads(2)


def make(i):
    def thunk():
        env = skirmish.SkirmishEnv(args.scenario, seed=skirmish.env_seed(args.seed, i),
                                   screen_size=args.screen)
        return ActionMasker(FlatActions(env), lambda e: e.action_masks())
    return thunk


env = DummyVecEnv([make(i) for i in range(args.envs)])
model = MaskablePPO("MultiInputPolicy", env, n_steps=256, batch_size=256, learning_rate=3e-4,
                    ent_coef=0.01, seed=args.seed, verbose=0)
start = time.time()
model.learn(total_timesteps=args.steps)
print(f"trained {args.steps} env steps on {args.scenario} at {args.screen}x{args.screen} "
      f"in {time.time() - start:.0f} s")

flat = FlatActions(skirmish.SkirmishEnv(args.scenario, screen_size=args.screen))


def policy(obs):
    """The trained policy as a player for skirmish.evaluate."""
    batched = {key: value[None] for key, value in obs.items()}
    mask = np.concatenate([obs["available_actions"].astype(bool), np.ones(4 * args.screen, bool)])
    action, _ = model.predict(batched, action_masks=mask[None], deterministic=True)
    return flat.action(action[0])


rows = [skirmish.evaluate(policy, args.scenario, episodes=args.episodes, seed=args.seed, name="MaskablePPO",
                           screen_size=args.screen)]
# The baselines play at the scenario's own screen size; the policy at --screen.
rows += [skirmish.evaluate(name, args.scenario, episodes=args.episodes, seed=args.seed)
         for name in ("NA", "RA", "AWN")]
for row in rows:
    print(f"{row['player']:12} {row['scenario']:4} wins {row['wins']:3} draws {row['draws']:3} "
          f"losses {row['losses']:3} score {row['score']:.3f}")
