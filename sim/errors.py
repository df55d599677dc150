"""The robot's exceptions: every one derives from :class:`supervisor.errors.DedsError` (the
CLI's exit 2, "bad input") and from the builtin that describes it best."""

from __future__ import annotations

from supervisor.errors import DedsError


class IKError(DedsError, ValueError):
    """A foot position is outside the workspace of its leg."""


class EnvConfigError(DedsError, ValueError):
    """An env config with an unknown key or a bad value."""


class DisallowedActionError(DedsError, RuntimeError):
    """An action the supervisor does not allow in the current state was requested."""


class ControlParamsError(DedsError, ValueError):
    """A control-loop setting outside its valid range."""


class FeatureError(DedsError, ValueError):
    """An unknown feature, or an environment that does not report what a feature reads."""


class TaskError(DedsError, ValueError):
    """An unknown task or reward weight."""


class LearnArgsError(DedsError, ValueError):
    """Bad input to ``deds learn``."""


class ReportArgsError(DedsError, ValueError):
    """Bad input to a report command."""
