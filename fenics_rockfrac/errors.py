"""The errors of bad input, by when they are found.

:class:`SceneError` is raised while a scene is validated, before any mesh exists: a key, a
value or a combination the format or the chosen method does not allow. :class:`SetupError` is
raised while a valid scene is set up, when the mesh shows that it cannot run as asked (an
interface the mesh does not resolve, a fixed step above the stability limit of the smallest
cell). Both name the key and what is allowed in one line, and the command line ends both with
exit status 2; neither is raised once stepping has begun.
"""

from __future__ import annotations

__all__ = ["InputError", "SceneError", "SetupError"]


class InputError(ValueError):
    """Bad input (a scene, a flag, a file); the message is one line naming what was wrong."""


class SceneError(InputError):
    """A scene is invalid; the message names the key and what is allowed."""


class SetupError(InputError):
    """A valid scene cannot be set up as asked on the mesh it gives (found before stepping)."""
