"""protocols: the paper's agent model as a script language, a rule engine and a protocol manager.

A robot is an extended FSA R = (S, E, A, T) whose transitions are rules
``(state, event, action, next_state)``. Its rules form a protocol set, decomposed into module
sets (one per functional module) that share the robot's one state. This package reads scripts
(``load``), validates them, fires their rules (``Engine``) and manages protocol sets at run time
(``ProtocolManager``). It knows nothing of physics: a world plugs in through ``Host``.
"""

from protocols.agent import Agent, Memory
from protocols.catalog import Catalog, default_catalog
from protocols.decisions import (
    LEARNED,
    SCRIPTED,
    BlockedPeer,
    ChoiceShape,
    Decider,
    DecisionPoint,
    FunctionDecider,
    HelpRequest,
    Option,
    Place,
    Reply,
    ScriptedDecider,
)
from protocols.engine import Engine, Firing
from protocols.errors import ScriptError
from protocols.host import Host
from protocols.loader import load, shipped_names
from protocols.manager import ProtocolManager
from protocols.messages import TO_ALL, TO_OTHERS, Job, Message
from protocols.model import Action, ActionKind, Address, Event, EventKind, Fate, Rule, State
from protocols.protocol_set import ModuleSet, ProtocolSet, Script

__all__ = [
    "LEARNED",
    "SCRIPTED",
    "TO_ALL",
    "TO_OTHERS",
    "Action",
    "ActionKind",
    "Address",
    "Agent",
    "BlockedPeer",
    "Catalog",
    "ChoiceShape",
    "Decider",
    "DecisionPoint",
    "Engine",
    "Event",
    "EventKind",
    "Fate",
    "Firing",
    "FunctionDecider",
    "HelpRequest",
    "Host",
    "Job",
    "Memory",
    "Message",
    "ModuleSet",
    "Option",
    "Place",
    "ProtocolManager",
    "ProtocolSet",
    "Reply",
    "Rule",
    "Script",
    "ScriptError",
    "ScriptedDecider",
    "State",
    "default_catalog",
    "load",
    "shipped_names",
]
