"""Exception hierarchy of rfp-sim.

Every error the package raises on purpose derives from :class:`RfpSimError`, so a caller can
catch the whole family with one clause and the CLI can turn any of them into a message and a
nonzero exit.
"""

from __future__ import annotations


class RfpSimError(Exception):
    """Root of all rfp-sim errors."""


class ModelError(RfpSimError):
    """A robot model cannot be loaded or is not supported."""


class UnknownRobotError(ModelError):
    """A robot name that is neither bundled nor a path to an existing file."""


class ModelFileError(ModelError):
    """A model file is missing or is not well-formed MJCF."""


class MissingInertialError(ModelError):
    """A body has no explicit ``<inertial>`` (Pinocchio would silently take mass 0)."""


class MissingSiteError(ModelError):
    """The end-effector site is not in the model."""


class UnsupportedJointError(ModelError):
    """A joint type other than a hinge (slide, ball, free)."""


class PolytopeError(RfpSimError):
    """A polytope computation received invalid input or its backend failed."""


class TrajectoryError(RfpSimError):
    """A trajectory file is missing, malformed, or planned for another robot."""


class PlanningFailed(RfpSimError):
    """The optimiser did not converge; carries the problem description and solver stats."""

    def __init__(self, message: str, *, problem: object = None, stats: dict | None = None):
        super().__init__(message)
        self.problem = problem
        self.stats = dict(stats or {})


class PredictionError(RfpSimError):
    """An onset prediction that cannot be made for these inputs (a controller the linear
    closed-loop model does not cover, a push with no component in the task space)."""


class DisturbanceError(RfpSimError):
    """A disturbance name or parameter is unknown, out of its range, or outside the run."""


class SimulationError(RfpSimError):
    """The simulation diverged or was configured inconsistently."""


class EpisodeError(RfpSimError):
    """An episode of a study could not run (an error, not a physical outcome): the study stops
    instead of recording it as a result."""


class ResumableError(RfpSimError):
    """The run stopped for a reason outside it (a lost Dask scheduler): what finished is
    kept, and the same command resumes. The command line exits with :attr:`exit_code`."""

    #: EX_TEMPFAIL of sysexits.h: a temporary failure, the user is invited to retry.
    exit_code = 75


class RfpSimWarning(UserWarning):
    """Something the user should know that does not stop the run (the CLI prints one line)."""
