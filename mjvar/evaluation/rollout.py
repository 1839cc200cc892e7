"""One episode of a controller in a dm_control environment: the loop every tool that
steps an environment itself runs (`mjvar.evaluation.protocol.gait`, `mjvar.render.camera.record_episode`,
the training's clips in `mjvar.render.clips`, and `mjvar.bench`'s dm_control baseline).

    episode = rollout(env, controller, on_step, seed=3, max_steps=200)

`controller`: anything with `act(observation) -> action` (an `mjvar.store.checkpoint.Controller`)
or such a function. `on_step(step, timestep)` is called after the reset (step 0) and after
every control step (1, 2, ...), before the next action is chosen: the place to take a
frame or read the physics. The episode's return is the sum of the rewards in step order.
The batched evaluator (`mjvar.evaluation.evaluator`) does not use this loop: it runs its episodes in C.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Callable, Optional


@dataclasses.dataclass
class Episode:
    reward: float                 # the return: the sum of the steps' rewards, in order
    length: int                   # control steps taken
    ended: str                    # "terminated", "time limit", "steps=<max_steps>" or "diverged"
    last: Any                     # the last dm_env TimeStep
    diverged: Optional[str] = None   # with ended == "diverged": the physics' error


def rollout(env, controller, on_step: Optional[Callable[[int, Any], None]] = None, *,
            seed: Optional[int] = None, max_steps: Optional[int] = None,
            stop_on_divergence: bool = False) -> Episode:
    """Reset `env` (to episode seed `seed`, if given: the task's next_episode_seed) and
    step it with `controller` until the episode ends or `max_steps` steps are taken.
    stop_on_divergence: a physics divergence (dm_control's PhysicsError) ends the episode
    with the return earned before it, as in the evaluator; otherwise it propagates."""
    act = controller.act if hasattr(controller, "act") else controller
    if seed is not None:
        env.task.next_episode_seed = int(seed)
    ts = env.reset()
    if on_step is not None:
        on_step(0, ts)
    reward, length, diverged = 0.0, 0, None
    while not ts.last() and (max_steps is None or length < max_steps):
        action = act(ts.observation["observations"])
        try:
            ts = env.step(action)
        except Exception as e:
            from dm_control.rl.control import PhysicsError
            if not (stop_on_divergence and isinstance(e, PhysicsError)):
                raise
            diverged = str(e)
            break
        length += 1
        reward += float(ts.reward)
        if on_step is not None:
            on_step(length, ts)
    if diverged is not None:
        ended = "diverged"
    elif ts.last():
        ended = "terminated" if ts.discount == 0 else "time limit"
    else:
        ended = f"steps={max_steps}"
    return Episode(reward=reward, length=length, ended=ended, last=ts, diverged=diverged)
