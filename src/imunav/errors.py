"""One error hierarchy for imunav.

Every error a user can cause with bad input or bad settings is an :class:`ImuNavError`;
the CLI turns it into one readable line and exit code 2. Lower-level errors are wrapped
with ``raise ReaderError(...) from err`` so the cause is kept for debugging.
"""

from __future__ import annotations


class ImuNavError(Exception):
    """Base class of every error imunav raises on purpose."""


class RecordError(ImuNavError, ValueError):
    """A record (ImuLog, Trajectory, ...) was built from arrays of the wrong shape or content."""


class ReaderError(ImuNavError):
    """An input file cannot be read: missing, empty, truncated, unknown layout or units."""


class UnitsError(ReaderError):
    """The units of a column cannot be known from the file; the message names the flags to give."""


class CalibrationError(ImuNavError):
    """No usable static period to calibrate from (biases, noise, levelling)."""


class SettingsError(ImuNavError, ValueError):
    """A settings value is out of its valid range."""


class EvaluationError(ImuNavError):
    """Ground truth cannot be associated with a trajectory (no time overlap, bad file)."""


class ImuNavWarning(UserWarning):
    """A repair was made (a bad row dropped, a gap flagged); the result is still usable."""


class DataQualityError(ReaderError):
    """Samples that cannot be trusted: beyond any sensor's range, clipped, frozen, too many spikes."""
