"""Questions to the operator: the prompt on stderr, the answer from stdin.

``input()`` writes its prompt to stdout, which a command's ``--json`` output
holds alone: a prompt there made that output no JSON document.
"""

from __future__ import annotations

import sys


def ask(prompt: str) -> str:
    """One line from stdin (without its newline) after ``prompt`` on stderr; EOFError at its end."""
    sys.stderr.write(prompt)
    sys.stderr.flush()
    line = sys.stdin.readline()
    if not line:
        raise EOFError
    return line.rstrip("\r\n")
