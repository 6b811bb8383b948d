"""Helpers for the tests that interrupt a command line in a child process."""

import signal


def terminal_sigint():
    """Gives the child the default SIGINT disposition it has in a terminal (use as ``preexec_fn``).

    A test run started in the background of a non-interactive shell (as a CI script may be) ignores
    SIGINT, and a child inherits that, so Ctrl-C would not reach the command under test."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
