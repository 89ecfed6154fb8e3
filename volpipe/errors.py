"""volpipe's error types, in one place (docs/architecture.md, "Errors").

Every error a user can cause is a :class:`ValueError` (or an :class:`OSError` for image
files) whose message is one line naming the file or config key, the value found and what
was expected. The command line (:mod:`volpipe.cli`) prints such errors as that one line with
exit status 2, without a traceback. :class:`UserError` is for errors in command-line input
that no other type describes.

The modules that raise these errors re-export them (``volpipe.scene.SceneError`` is
``volpipe.errors.SceneError``), so either import works. This module imports nothing, so
any layer may use it.
"""
from __future__ import annotations

__all__ = ["UserError", "KeyPathError", "SceneError", "ConfigError", "SweepError",
           "KeyframeError", "RangeError", "CameraError", "TransferError", "VolumeError",
           "FormatError", "ImageError", "YAMLInputError"]


class UserError(Exception):
    """An error in the user's command-line input: printed as one line, exit status 2."""


class KeyPathError(ValueError):
    """A dotted key path (``render.step``, ``transfer.f.opacity.1.1``) that cannot be read
    or set in a config tree."""


class SceneError(ValueError):
    """A scene value outside what the schema allows; the message names the key path."""


class ConfigError(ValueError):
    """A workflow configuration value that is missing, of the wrong type or not allowed."""


class SweepError(ValueError):
    """A sweep config value that is missing, of the wrong type or not allowed."""


class KeyframeError(KeyPathError):
    """A key path or keyframe value that cannot be used."""


class RangeError(ValueError):
    """A value range that cannot be determined or used."""


class CameraError(ValueError):
    """A camera that cannot be built (degenerate direction, view-up parallel to it, ...)."""


class TransferError(ValueError):
    """A transfer-function value that is not allowed; the message names the key path."""


class VolumeError(ValueError):
    """A volume or grid whose shape, spacing or values cannot be used."""


class FormatError(ValueError):
    """A file that does not follow its format (the message names the file,
    what was found and what was expected)."""


class ImageError(OSError, ValueError):
    """An image file that cannot be read or written (the message names the file)."""


class YAMLInputError(ValueError):
    """YAML text that volpipe's safe loader refuses (the message names the source)."""
