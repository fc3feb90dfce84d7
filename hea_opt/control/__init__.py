"""Controllers: one ``step(state, reference) -> ControlOutput`` interface for all of them."""

from hea_opt.control.base import Controller, ControlOutput, FeedforwardController

__all__ = ["ControlOutput", "Controller", "FeedforwardController"]
