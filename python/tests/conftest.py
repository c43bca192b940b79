"""Test set-up: PySC2 (optional) imported with its Python 3.11 mend."""

import os
import random

import pytest


def import_pysc2():
    """PySC2 4.0.0's modules, or a skip saying why they cannot be imported.

    Two mends, for this test set-up only: PySC2's ``lib/colors.py`` calls
    ``random.shuffle(palette, lambda: 0.5)``, whose second argument Python 3.11 removed,
    so the old two-argument shuffle stands in while PySC2 imports; and s2clientprotocol's
    generated protos need protobuf <= 3.20 or its pure-Python implementation.
    """
    os.environ.setdefault("PROTOCOL_BUFFERS_PYTHON_IMPLEMENTATION", "python")
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    shuffle = random.shuffle

    def shuffle_with_random(x, rnd=None):
        if rnd is None:
            return shuffle(x)
        # Python 3.10's shuffle with a random function.
        for i in reversed(range(1, len(x))):
            j = int(rnd() * (i + 1))
            x[i], x[j] = x[j], x[i]

    random.shuffle = shuffle_with_random
    try:
        from pysc2.agents import base_agent, random_agent, scripted_agent
        from pysc2.env import run_loop, sc2_env
        from pysc2.lib import actions, features
    except ImportError as error:
        pytest.skip(f"PySC2 cannot be imported here ({error}); "
                    "scripts/test-python installs it (pysc2==4.0.0)")
    finally:
        random.shuffle = shuffle
    return dict(base_agent=base_agent, random_agent=random_agent, scripted_agent=scripted_agent,
                run_loop=run_loop, sc2_env=sc2_env, actions=actions, features=features)


@pytest.fixture(scope="session")
def pysc2():
    return import_pysc2()
