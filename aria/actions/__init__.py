"""Actions layer (thesis 3.3, 4.4): curves, envelopes, action files, groups, the compositor."""

from aria.actions.actionfile import ALL_GROUP, ActionDef, ActionFile, GroupDef, MicroActionDef, load_action_file, parse_action_file
from aria.actions.compositor import ActionEvent, Compositor, GroupState, Overrides, UnknownAction, UnknownActor, UnknownGroup

__all__ = ["ALL_GROUP", "ActionDef", "ActionFile", "GroupDef", "MicroActionDef", "load_action_file",
           "parse_action_file", "ActionEvent", "Compositor", "GroupState", "Overrides", "UnknownAction",
           "UnknownActor", "UnknownGroup"]
