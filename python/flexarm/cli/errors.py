"""The command line's own error: something the user can fix, printed as one line."""

from __future__ import annotations

from ..errors import FlexarmError


class UsageError(FlexarmError):
    """An error the user can fix (bad spec, missing file); printed as one line naming the file
    and key, exit status 2."""
