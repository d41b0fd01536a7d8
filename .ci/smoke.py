"""Smoke test of an installed wheel, run from a folder outside the checkout.

The repository's top-level folders (``planners/``, ``envs/``...) must not be importable: only the
one ``armtable`` namespace is installed. Then: import, make an env and a vector env, solve obj1
with gm, verify.
"""

import importlib.util
import sys


def main() -> None:
    for name in ("planners", "envs", "agents", "experiments"):
        if importlib.util.find_spec(name) is not None:
            sys.exit(f"smoke: top-level package {name!r} is importable; only 'armtable' may be installed")

    import gymnasium as gym

    import armtable
    import armtable.envs
    from armtable.planners import make_options, solve, verify_solution
    from armtable.planners.problem import paper_instance

    assert armtable.__version__ != "0+unknown", "smoke: the installed package has no version metadata"
    env = gym.make("armtable.envs:armtable/GoalOrdering-v1")
    obs, _info = env.reset(seed=0)
    assert obs in env.observation_space, "smoke: observation outside its space"
    vec = gym.make_vec("armtable/GoalOrdering-v1", num_envs=2, vectorization_mode="vector_entry_point")
    obs, _info = vec.reset(seed=0)
    assert vec.action_masks().shape == (2, vec.single_action_space.n), "smoke: vector env masks"
    instance = paper_instance("obj1")
    plan = solve(instance, "gm", make_options("gm", max_orders=1))
    verdict = verify_solution(instance, plan.to_dict())
    assert verdict.valid, f"smoke: gm's plan of obj1 is invalid: {verdict.errors}"
    where = armtable.envs.__file__
    print(f"smoke: ok (armtable {armtable.__version__}, {where}; obj1 gm T = {plan.working_time:.4f} s)")


if __name__ == "__main__":
    main()
