"""Errors raised by rail_dyn. Imports nothing from the rest of the package."""

__all__ = ["RailDynError", "ScenarioError", "SimulationDiverged", "ScenarioWarning"]


class RailDynError(Exception):
    """Base class of every error rail_dyn raises on purpose."""


class ScenarioError(RailDynError, ValueError):
    """A scenario or parameter value is missing, unknown or out of range.

    The message names the dotted field, the value given and what is allowed,
    and is raised before any stepping starts.
    """


class SimulationDiverged(RailDynError):
    """The stepping produced a non-finite state or a contact force beyond any the model
    represents; the message names the step, the time, what diverged and the likely cause."""


class ScenarioWarning(UserWarning):
    """A valid scenario that probably does not do what was meant (a defect the run never
    reaches); the command line prints it as one line."""
