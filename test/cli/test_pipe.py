"""`toc-ros` writing into a pipe whose reader has gone: a quiet stop, not an error."""

import subprocess
import sys

from toc_ros.cli.main import EXIT_PIPE_CLOSED


def test_closed_stdout_pipe_ends_quietly_with_the_sigpipe_status():
    # the read end is closed before the command has written anything (the interpreter takes
    # far longer to start), so its first write or flush meets EPIPE, as under `| head -0`
    p = subprocess.Popen([sys.executable, "-m", "toc_ros.cli.main", "plan", "--grid", "300"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    _, err = p.communicate(timeout=120)
    assert err.decode() == ""
    assert p.returncode == EXIT_PIPE_CLOSED == 141  # 128 + SIGPIPE, what a shell reports
