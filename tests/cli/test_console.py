"""The one-line messages the command line writes to stderr."""

import contextlib
import io

from gltrack.cli.console import error_line


def test_every_message_is_one_line():
    buf = io.StringIO()
    with contextlib.redirect_stderr(buf):
        error_line("a\nb\r\nc")
    assert buf.getvalue() == "gltrack: error: a b c\n"
