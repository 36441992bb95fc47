"""Environments: the low level of RL-TOPs (primitive actions, low- and high-level state).

:func:`make_environment` builds the world a domain's ``environment`` line names,
through a registry third-party packages extend with the ``rltops.environments``
entry point.  :class:`Gridworld` is the paper's five-room world; :class:`LocalView` the same
world seen through a k × k window around the agent (an :class:`ArrayEnv`).
"""

from __future__ import annotations

from rltops.envs.arrays import ArrayEnv, Box, LabelsOwnState, is_array_env, labels_own_state
from rltops.envs.base import (
    ContinuousEnv,
    Env,
    Episodic,
    IndexesHighLevel,
    KnowsDistances,
    SamplesStarts,
    Seed,
    SettableState,
    TabularEnv,
    TextPicture,
    condition_holds,
    indexes_high_level,
    is_continuous,
    is_episodic,
    is_tabular,
    knows_distances,
    samples_starts,
    settable,
)
from rltops.envs.binding import binding_error
from rltops.envs.flags import FlagMarks
from rltops.envs.gridworld import ACTIONS, Gridworld, LocalView
from rltops.envs.layout import Layout, LayoutError, load_layout, packaged_layouts, parse_layout
from rltops.envs.reach import greedy_reach_fraction, policy_episode, reach_fraction_of_actions
from rltops.envs.registry import (
    ENTRY_POINT_GROUP,
    EnvironmentFactory,
    available_environments,
    environment_factory,
    make_environment,
    register_environment,
    unregister_environment,
)

__all__ = [
    "ACTIONS",
    "ENTRY_POINT_GROUP",
    "ArrayEnv",
    "Box",
    "ContinuousEnv",
    "Env",
    "EnvironmentFactory",
    "Episodic",
    "FlagMarks",
    "Gridworld",
    "IndexesHighLevel",
    "KnowsDistances",
    "LabelsOwnState",
    "Layout",
    "LayoutError",
    "LocalView",
    "SamplesStarts",
    "Seed",
    "SettableState",
    "TabularEnv",
    "TextPicture",
    "available_environments",
    "binding_error",
    "condition_holds",
    "environment_factory",
    "greedy_reach_fraction",
    "indexes_high_level",
    "is_array_env",
    "is_continuous",
    "is_episodic",
    "is_tabular",
    "knows_distances",
    "labels_own_state",
    "load_layout",
    "make_environment",
    "packaged_layouts",
    "parse_layout",
    "policy_episode",
    "reach_fraction_of_actions",
    "register_environment",
    "samples_starts",
    "settable",
    "unregister_environment",
]
