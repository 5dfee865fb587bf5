"""ost_v0: the Object-Sorting Task of Lin & Hsu (1996) as a PettingZoo parallel environment.

## Description
N robots search a rectangular area, partitioned equally into one subarea per robot, for M
stationary objects. Object i needs n_i robots at once to move; a group carries it at carrying
speed to its destination. Every robot runs a protocol script (default ``hcp``, the paper's
help-based cooperation protocol): rules ``(state, event, action, next_state)`` of its search,
motion and cooperation module sets, fired by sensed objects, received messages and conditions.
Physics is pymunk: robots collide with walls, each other and objects.

## Agents
``robot_0`` .. ``robot_{N-1}``, all present until the episode ends.

## Action Space
With every module scripted (the default), ``Discrete(1)`` per robot: the only action is the no-op 0.

``learned_modules`` hands a module's decisions to the robots' actions (the other modules keep the
script): ``("cooperation",)`` for every robot, or ``{"cooperation": [0], "motion": [1, 2]}``.

- **cooperation**: M-offer-help, M-select-partner and M-resolution, when the robot's rules raise
  one. ``Discrete(1 + C)``, C = max(K + 1, 2^K), K = ``decision_options`` (default 4): the K best
  options by the rule's own ranking are shown and selectable.
  - offer-help (a help request arrived in an AVAIL state): ``1 + k`` replies to request k (the
    robot then stands in its reply state until accept or reject); ``1 + K`` declines: no reply,
    the request stays deferred and is offered again when the robot next enters a state that
    handles it; the requester's wait timeout covers a request nobody answers.
  - select-partner (replies reached a WAITING requester): ``1 + b`` accepts the options whose bits
    are set in b, at most the helpers still needed (``needed``); accepting fewer, or none (b = 0),
    keeps the robot WAITING for more replies; every other replier is rejected (and returns to its
    work). In ``hcp`` the rule re-enters WAITING, so the wait timeout counts from this reply.
  - resolution (a blocked broadcast reached a BLOCKED robot): ``1 + k`` offers help to blocked
    robot k; choosing itself means "I am the one to be helped" (it returns to WAITING).
- **motion**: the velocity command, on every tick the robot's behaviour moves it (sweeping, to a
  job, to its resume point, home; not while it holds an object: the group moves with it, nor while
  it stands in a reply state). ``Box(-1, 1, (2,), float64)``, times the top speed; the world clips
  it to the top speed. The target the FSA chose is in the observation. Grasp and release stay
  scripted.
- **search**: the next cell of the robot's own subarea to sweep (cells of a grid each small enough
  that a robot at its centre senses all of it), raised whenever a sweeping robot needs a new
  target (none yet, the target reached or covered, or no headway on it for 5 s). Actions
  ``1 + C + g`` for cell g (row-major, rows along the subarea's longer side), masked to the
  uncovered cells; the robot then navigates to the cell's centre, covering what it passes.
  C-subarea-searched fires, for scripted and learned search alike, once every own cell is
  covered. With cooperation the blocks share one ``Discrete``.
- motion with cooperation or search: ``Dict(decision=Discrete(...), velocity=Box)``.

An action outside the mask raises ValueError and changes nothing; ``illegal_action="noop"`` makes
it the script's choice instead (the no-op when nothing is pending). ``env.scripted_action(agent)``
is the action that gives the pending decision the script's choice, ``env.pending()`` the typed
decision points (``protocols.decisions``: HelpRequest, Reply, BlockedPeer options).

## Steps and decisions
A learned decision pauses its robot's processing exactly where the rule raised it; nothing else
of the tick happens until the next ``step(actions)`` answers it, and the tick resumes where it
stopped (so answering with ``scripted_action`` replays the scripted episode bit for bit). Every
robot is present in every step and must act; robots with nothing pending have only the no-op
open. ``step_mode="tick"`` (default): a step runs at most one tick (it ends early at a pause);
``step_mode="decision"``: a step runs scripted ticks until some learned decision is pending or the
episode ends, without building observations for the ticks in between. Rewards are summed over the
ticks a step ran; ``infos[agent]["ticks"]`` says how many (0 for a step that ended at a pause
before its tick finished), ``infos[agent]["decision"]`` the kind of its pending decision (an index
into ``ost_env.decision_space.KINDS``, -1 for none).

Infos hold numbers only, with the same keys from ``reset()`` on (clients such as TorchRL and
Tianshou build tensor specs from them): ``state`` (an index into ``env.state_names``),
``last_rule`` (an index into ``env.rule_labels``, -1 before any rule fired), ``ticks``,
``decision``, and the step's reward components ``delivered``, ``delivery_reward`` and
``tick_cost`` (their sum is the reward).

## Observation Space
A ``Box`` of float32 per robot, laid out by ``ost_env.observation.robot_layout`` (the table below
is generated from it; for ``hcp``):

{observation_table}
With a learned module the observation is ``Dict(observation=Box, action_mask=Box(0, 1, (n,),
int8))`` (``decision_mask`` instead of ``action_mask`` when motion is learned beside a discrete
module, and no mask for motion alone), the Box extended by these fields (K = 4 and the default
scene's 36 cells shown; the subarea and coverage fields only with a learned search module):

{decision_table}
``state()`` gives the global state: every robot's observation, then per object its location,
destination, n_i / n_max and a one-hot status (at origin, carried, delivered).

## Rewards
Shared team reward: ``delivery_reward`` (1.0) per object delivered this tick minus ``tick_cost``
(0.001) per tick. The components are in ``infos[agent]``: ``delivered``, ``delivery_reward``,
``tick_cost``.

## Starting State
Robots at the home points of their subareas; objects placed at random from the seed (n_i uniform
in 1..n_max, no overlaps), or the explicit ``objects`` scene.

## Episode End
Termination when every object is delivered; truncation at ``max_cycles`` ticks.
``env.episode_record()`` gives the episode's record (with ``record_in_infos=True`` the last step's
infos carry it too, under ``"ost_episode"``; ``"episode"`` belongs to Gymnasium's and SB3's
monitors): completed, ticks, seconds, delivered,
n_objects, messages (by type), deadlocks entered / resolved / unresolved, deadlocked ticks,
transient deadlock verdicts (``ost_env.oracle``), stalls, stalled ticks and the longest run
without progress (``ost_env.stalls``), and ticks spent in each state (summed over robots).

## Arguments
Every field of :class:`ost_env.config.OSTConfig` is a keyword argument (unknown keys are rejected
with the list of valid ones): n_robots, n_objects, n_max, objects, depots, allow_unsolvable,
script, max_cycles, render_mode, area_width, area_height, speed, carry_speed, sensing_radius, dt,
robot_radius, latency, wait_timeout, blocked_timeout, priority, delivery_reward, tick_cost,
record_trace, record_in_infos, learned_modules, step_mode, decision_options, illegal_action. Each
has a valid range (in its docstring): a value outside it, a non-finite number or a wrong type
raises ValueError naming the field and the range, before anything is built; numpy numbers are
accepted and stored as Python numbers. Sizes are bounded (n_robots <= 1024, n_objects <= 1024, area
sides <= 1000 m), and a robot moves less than its radius per physics substep (``speed * dt / 4 <
robot_radius``). With an explicit scene (``objects``) leave out n_objects and n_max, or give the
values the scene implies: a contradiction is an error.

## Calls
``reset(seed=None, options=None)``: ``seed`` is None or an int >= 0 (ValueError otherwise, a
bool included); a seed restarts the env's stream of episode seeds, and an unseeded reset takes
the stream's next seed (fresh entropy only before any seed), kept in ``env.seed_used``;
``options`` is None or a dict, whose keys are accepted and ignored (the env defines no options).
``step`` before ``reset()`` or after the episode ended raises RuntimeError; a rejected action
raises before anything changes. ``close()`` releases the renderer; afterwards ``step()`` and
``render()`` raise RuntimeError until ``reset()`` reopens the env (the record and the trace stay
readable). The AEC form (``env()``, ``raw_env()``) checks each agent's action at that agent's
own step and keeps nothing of a rejected one; a done agent's step takes ``None``, and a step
once every agent is done raises RuntimeError.

## Version History
- v0: initial release.
"""

from __future__ import annotations

from typing import Any

from pettingzoo.utils.env import AECEnv

from ost_env.aec import OSTAECEnv, OSTOrderEnforcingWrapper
from ost_env.env import OSTParallelEnv
from ost_env.observation import robot_layout
from protocols.loader import load


def parallel_env(**config: Any) -> OSTParallelEnv:
    """The parallel environment; keyword arguments are :class:`OSTConfig` fields."""
    return OSTParallelEnv(**config)


def raw_env(**config: Any) -> AECEnv[str, Any, Any]:
    """The AEC form, through PettingZoo's parallel-to-AEC conversion, each action checked."""
    return OSTAECEnv(parallel_env(**config))


def env(**config: Any) -> AECEnv[str, Any, Any]:
    """The AEC form with PettingZoo's order-enforcing wrapper (a step after the end raises)."""
    return OSTOrderEnforcingWrapper(raw_env(**config))


def _card() -> str:
    states = tuple(s.name for s in load("hcp").default.states)
    return robot_layout(states).markdown()


def _decision_card() -> str:
    from ost_env.decision_channel import decision_fields
    from ost_env.observation import Layout

    return Layout(decision_fields(4, cells=36)).markdown()


__doc__ = (
    (__doc__ or "")
    .replace("{observation_table}", _card())
    .replace("{decision_table}", _decision_card())
)
