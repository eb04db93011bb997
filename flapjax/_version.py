"""The installed version of flapjax (from the package metadata, `pyproject.toml`)."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("flapjax")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "0+unknown"
