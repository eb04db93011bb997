"""The errors flapjax raises, and the exit codes the command line maps them to.

- `FlapjaxError`: the base of every flapjax error.
- `InputError` (exit 2): bad input, i.e. a config key, a parameter value, a path or a file. The
  message is one line and names the key or the value. `ConfigError` is its old name and still
  works.
- `SolveError` (exit 1): valid input whose solve failed (a non-finite state, an unstable orbit,
  no root where one was asked for). Inside `jit` the solver reports failures through
  `flapjax.solve.RESULTS` instead.
"""

from __future__ import annotations


class FlapjaxError(Exception):
    """Base class of the errors flapjax raises."""

    #: exit status of the `flapjax` command for this error
    exit_code: int = 1


class InputError(FlapjaxError, ValueError):
    """Bad input: a config key, a parameter value, a path or a file. The message is one line."""

    exit_code = 2


class SolveError(FlapjaxError, RuntimeError):
    """A solve on valid input failed: non-finite, unstable, or no solution where one was asked."""

    exit_code = 1


#: the former name of `InputError` (flapjax 0.1), kept as an alias.
ConfigError = InputError

__all__ = ["ConfigError", "FlapjaxError", "InputError", "SolveError"]
